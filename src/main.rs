//! The `phongrt` command; everything it does is in [`phongrt::cli`].

/// mimalloc instead of the system's malloc: large buffers (meshes, BVH builds) are reused
/// instead of being returned to the kernel and faulted in again page by page.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    std::process::exit(phongrt::cli::main());
}
