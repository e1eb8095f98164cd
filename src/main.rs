//! The `phongrt` command; everything it does is in [`phongrt::cli`].

fn main() {
    std::process::exit(phongrt::cli::main());
}
