//! The `phongrt` command; everything it does is in [`phongrt::cli`].

/// mimalloc instead of glibc's malloc: large buffers (meshes, BVH builds) are reused instead of
/// being returned to the kernel and faulted in again page by page. Whole process, medians of
/// 20 interleaved runs: big_mesh at 16 spp 135 -> 105 ms, the 1M-triangle torus 675 -> 413 ms,
/// spheres 17.9 -> 16.9 ms.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    std::process::exit(phongrt::cli::main());
}
