//! Which instruction set the ray traversal runs on, chosen once at run time, and the one place
//! that calls code compiled for instructions the build itself does not assume.
//!
//! The default build assumes only its target's baseline (SSE2 on x86-64), so one binary runs on
//! every CPU of its architecture. [`Simd::detect`] asks the CPU once which of the faster levels
//! it has ([`Level::Avx2`]: AVX2, FMA, BMI and the x86-64-v3 set; [`Level::Avx512`]: AVX-512
//! F/VL/BW/DQ/CD on top). Work that should run at the chosen level implements [`SimdWork`]:
//! [`Simd::dispatch`] runs its one generic body inside a function compiled for that level, with
//! the [`Kernels`] of that level, so everything the body inlines (traversal loops, ray tests) is
//! compiled for it too. Every kernel has a portable version, compiled on every platform, and each
//! level's kernels compute exactly the same bits, so images never depend on the CPU.
//!
//! The AVX-512 level runs the AVX2 level's functions, compiled for x86-64-v3, except the packet
//! traversals that test a group of rays against a box or triangle: [`Kernels::groups`] runs
//! those in functions compiled for x86-64-v4 whose group tests take sixteen rays in one register
//! (`avx512.rs`). The rest stays compiled for AVX2 because LLVM left the sphere tests' lane
//! loops scalar under AVX-512, which made the sphere scenes slower (docs/performance.md); and
//! because it is the same code, it is compiled once for both levels, whose [`Avx2`] kernels
//! choose the group traversals at run time.
//!
//! Code reaches a level's function only by being inlined into it; anything compiled apart (a
//! closure the optimizer keeps out of line, an iterator adaptor such as `Iterator::any` or
//! `Iterator::sum`, a function without `#[inline(always)]`) is compiled for the portable level
//! and calls the kernels as functions. So the hot paths are plain loops, `#[inline(always)]`
//! functions, and traits with `#[inline(always)]` methods where a callback is needed. The one way
//! to compile a body apart at the level is [`Kernels::apart`]: the packet traversals go that way,
//! compiled once per level instead of into every pass of the renderer, which kept the library's
//! release build at minutes of LLVM time for three functions of a megabyte each.
//!
//! The environment variable `PHONGRT_SIMD` (`portable`, `avx2` or `avx512`) asks for a level, for
//! tests and measurements; a level the CPU lacks is never used (the best one it has is taken).
//!
//! # Why the `unsafe` here is sound
//!
//! Calling a function compiled with `#[target_feature]` is undefined behavior on a CPU without
//! those features, so Rust makes such calls `unsafe` from code compiled without them. A [`Simd`]
//! holds a level only after [`Level::is_supported`] asked the CPU for every feature that level's
//! functions enable, and its field is private, so no other code can make one that claims more. The
//! kernel tokens ([`Avx2`], [`Avx512Groups`]) have private fields too and are only made by
//! `dispatch` after that check, or from a token of the same level: holding one proves the CPU
//! has the features its kernels use.

#![allow(unsafe_code)]

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

use glam::Vec3;

use crate::geometry::{
    BoxPlanes, LaneHits, LaneRays, LaneTriangleRays, SurfaceLanes, SurfacePoints, WideNode, WideRay,
};
use crate::shade::{PointLanes, TowardsLanes};

/// An instruction set level of the traversal kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// What every CPU of the build target has; obvhs's own node test.
    Portable,
    /// x86-64-v3: AVX2, FMA, BMI1/2, LZCNT, POPCNT and SSE4.2.
    Avx2,
    /// x86-64-v4: [`Level::Avx2`] plus AVX-512 F, VL, BW, DQ and CD.
    Avx512,
}

impl Level {
    /// Every level, slowest first.
    pub const ALL: [Level; 3] = [Level::Portable, Level::Avx2, Level::Avx512];

    /// The name `PHONGRT_SIMD` takes.
    pub fn name(self) -> &'static str {
        match self {
            Level::Portable => "portable",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }

    /// Whether this CPU has every feature the level's code is compiled with.
    pub fn is_supported(self) -> bool {
        match self {
            Level::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => x86::has_avx2(),
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => x86::has_avx2() && x86::has_avx512(),
            #[cfg(not(target_arch = "x86_64"))]
            Level::Avx2 | Level::Avx512 => false,
        }
    }
}

impl std::fmt::Display for Level {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A level this CPU supports (see the module docs for why that matters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Simd {
    level: Level,
}

impl Simd {
    /// The portable level, which every CPU runs.
    pub const PORTABLE: Simd = Simd {
        level: Level::Portable,
    };

    /// `level`, when this CPU supports it.
    pub fn new(level: Level) -> Option<Simd> {
        level.is_supported().then_some(Simd { level })
    }

    /// The level to use: the one `PHONGRT_SIMD` names when the CPU supports it, else the fastest
    /// the CPU supports. Decided once per process.
    pub fn detect() -> Simd {
        static CHOSEN: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
        *CHOSEN.get_or_init(|| {
            let asked = std::env::var("PHONGRT_SIMD").ok();
            let asked = Level::ALL
                .into_iter()
                .find(|l| asked.as_deref() == Some(l.name()));
            asked.and_then(Simd::new).unwrap_or_else(Simd::fastest)
        })
    }

    /// The fastest level this CPU supports.
    pub fn fastest() -> Simd {
        [Level::Avx512, Level::Avx2]
            .into_iter()
            .find_map(Simd::new)
            .unwrap_or(Simd::PORTABLE)
    }

    /// Every level this CPU supports, slowest first.
    pub fn supported() -> Vec<Simd> {
        Level::ALL.into_iter().filter_map(Simd::new).collect()
    }

    /// The level.
    pub fn level(self) -> Level {
        self.level
    }

    /// Runs `work` compiled for this level, with this level's kernels.
    #[inline(always)]
    pub fn dispatch<W: SimdWork>(self, work: W) -> W::Output {
        match self.level {
            Level::Portable => work.run(Portable),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: a Simd holds Avx2 only when the CPU has every feature run_avx2 enables.
            Level::Avx2 => unsafe { x86::run_avx2(Avx2::new(false), work) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: likewise, and it holds Avx512 only when the CPU has AVX-512 too, which
            // is what `Avx2::new(true)` asks of its caller.
            Level::Avx512 => unsafe { x86::run_avx2(Avx2::new(true), work) },
            #[cfg(not(target_arch = "x86_64"))]
            Level::Avx2 | Level::Avx512 => work.run(Portable),
        }
    }
}

impl Default for Simd {
    fn default() -> Self {
        Simd::detect()
    }
}

/// Work with one generic body for every level. `run` should be `#[inline(always)]`, so that it
/// is compiled into the level's own function rather than once at the portable level.
pub trait SimdWork {
    /// What the work gives.
    type Output;
    /// Does the work with `kernels`.
    fn run<K: Kernels>(self, kernels: K) -> Self::Output;
}

/// The operations that have a faster version at some level.
pub trait Kernels: Copy {
    /// How many rays of a group ([`crate::geometry::LANES`]) one register holds: what one box
    /// or triangle test of a group's rays costs, in tests of a full register.
    const RAY_LANES: usize;

    /// The children of a [`WideNode`] that `ray` enters (a bit each) and where it enters them,
    /// as [`crate::geometry::wide_node_hits_portable`] computes them, bit for bit.
    fn wide_node_hits(self, node: &WideNode, ray: &WideRay) -> (u32, [f32; 8]);

    /// Which of the [`Kernels::RAY_LANES`] rays of a group from lane `from` (a multiple of
    /// `RAY_LANES`) meet one box within their intervals, a bit each from bit 0
    /// ([`crate::geometry::lanes_box_hits_portable`]).
    fn lanes_box_hits(self, rays: &LaneRays, planes: &BoxPlanes, from: usize) -> u32;

    /// The watertight test of one triangle for the rays in `active` (a bit each from bit 0) of
    /// the [`Kernels::RAY_LANES`] from lane `from`, keeping the nearer hits
    /// ([`crate::geometry::lanes_triangle_portable`]).
    fn lanes_triangle(
        self,
        rays: &LaneTriangleRays,
        vertices: &[[f32; 3]; 3],
        index: u32,
        from: usize,
        active: u32,
        best: &mut LaneHits,
    ) -> u32;

    /// Points near spheres re-projected onto them, with the outward normals there
    /// ([`crate::geometry::surface_points_portable`]).
    fn surface_points(self, lanes: &SurfaceLanes) -> SurfacePoints;

    /// The unit directions and distances from eight points to one light position
    /// ([`crate::shade::towards_lanes_portable`]).
    fn towards_lanes(self, points: &PointLanes, to: Vec3) -> TowardsLanes;

    /// Eight vectors scaled to unit length, and which lanes that leaves finite
    /// ([`crate::shade::normalize_lanes_portable`]).
    fn normalize_lanes(self, v: &PointLanes) -> (PointLanes, u32);

    /// Asks the CPU to bring `item`'s cache lines in ahead of its use (a hint: nothing at the
    /// portable level).
    fn prefetch<T: ?Sized>(self, item: &T);

    /// Runs `work`, the packet traversals that use the group tests, with kernels whose group
    /// tests are inlined into it: at the AVX-512 level in a function of its own compiled for
    /// AVX-512 (with [`Avx512Groups`]), elsewhere in place.
    fn groups<W: SimdWork>(self, work: W) -> W::Output;

    /// Runs `work` with these kernels in a function of its own, compiled for this level: for
    /// traversal bodies that several callers share, which inlined into each of them would make
    /// functions that LLVM takes minutes to compile.
    fn apart<W: SimdWork>(self, work: W) -> W::Output;
}

/// The portable kernels.
#[derive(Clone, Copy, Debug)]
pub struct Portable;

impl Kernels for Portable {
    const RAY_LANES: usize = crate::geometry::PORTABLE_LANES;

    #[inline(always)]
    fn wide_node_hits(self, node: &WideNode, ray: &WideRay) -> (u32, [f32; 8]) {
        crate::geometry::wide_node_hits_portable(node, ray)
    }

    #[inline(always)]
    fn lanes_box_hits(self, rays: &LaneRays, planes: &BoxPlanes, from: usize) -> u32 {
        crate::geometry::lanes_box_hits_portable(rays, planes, from)
    }

    #[inline(always)]
    fn lanes_triangle(
        self,
        rays: &LaneTriangleRays,
        vertices: &[[f32; 3]; 3],
        index: u32,
        from: usize,
        active: u32,
        best: &mut LaneHits,
    ) -> u32 {
        crate::geometry::lanes_triangle_portable(rays, vertices, index, from, active, best)
    }

    #[inline(always)]
    fn surface_points(self, lanes: &SurfaceLanes) -> SurfacePoints {
        crate::geometry::surface_points_portable(lanes)
    }

    #[inline(always)]
    fn towards_lanes(self, points: &PointLanes, to: Vec3) -> TowardsLanes {
        crate::shade::towards_lanes_portable(points, to)
    }

    #[inline(always)]
    fn normalize_lanes(self, v: &PointLanes) -> (PointLanes, u32) {
        crate::shade::normalize_lanes_portable(v)
    }

    #[inline(always)]
    fn prefetch<T: ?Sized>(self, _: &T) {}

    #[inline(always)]
    fn groups<W: SimdWork>(self, work: W) -> W::Output {
        work.run(self)
    }

    #[inline(always)]
    fn apart<W: SimdWork>(self, work: W) -> W::Output {
        run_portable(work)
    }
}

/// `work` at the portable level, in a function of its own ([`Kernels::apart`]).
#[inline(never)]
fn run_portable<W: SimdWork>(work: W) -> W::Output {
    work.run(Portable)
}

/// The kernels of the AVX2 level, and of the AVX-512 level outside [`Kernels::groups`]: a value
/// exists only on a CPU with [`Level::Avx2`], and one whose `groups` run sixteen rays to a
/// register ([`Avx512Groups`]) only on a CPU with [`Level::Avx512`].
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx2 {
    /// Whether [`Kernels::groups`] runs its work with [`Avx512Groups`].
    wide_groups: bool,
}

#[cfg(target_arch = "x86_64")]
impl Avx2 {
    /// The kernels, with the AVX-512 group traversals when `wide_groups`. Safety: the CPU has
    /// what [`Level::Avx2`] needs, and what [`Level::Avx512`] needs when `wide_groups`.
    #[inline(always)]
    unsafe fn new(wide_groups: bool) -> Avx2 {
        Avx2 { wide_groups }
    }

    /// [`Kernels::groups`]: with [`Avx512Groups`] in their own function when the CPU has
    /// AVX-512, else where they are.
    #[inline(always)]
    fn run_groups<W: SimdWork>(self, work: W) -> W::Output {
        if self.wide_groups {
            // SAFETY: an Avx2 with wide groups exists only on a CPU with what
            // run_avx512_groups enables (see `Avx2::new`).
            unsafe { x86::run_avx512_groups(work) }
        } else {
            work.run(self)
        }
    }

    /// The kernels [`Kernels::apart`] runs with.
    #[inline(always)]
    fn outside_groups(self) -> Avx2 {
        self
    }
}

/// The AVX-512 kernels inside [`Kernels::groups`]: [`Avx2`]'s, with group tests of sixteen
/// rays inlined into code compiled for AVX-512 (their [`Kernels::apart`] runs with the
/// [`Avx2`] kernels of the AVX-512 level). A value exists only on a CPU with [`Level::Avx512`].
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx512Groups {
    _proof: (),
}

#[cfg(target_arch = "x86_64")]
impl Avx512Groups {
    /// Runs its work in place, already inside the AVX-512 function.
    #[inline(always)]
    fn run_groups<W: SimdWork>(self, work: W) -> W::Output {
        work.run(self)
    }

    /// The kernels [`Kernels::apart`] runs with: the AVX-512 level's outside the groups.
    #[inline(always)]
    fn outside_groups(self) -> Avx2 {
        // SAFETY: an Avx512Groups exists only on a CPU with AVX-512 (see the type).
        unsafe { Avx2::new(true) }
    }
}

/// Both x86 levels use the AVX2 node test (AVX-512 has nothing to add to an 8-wide test of one
/// ray) and the AVX2 shading kernels; AVX-512 tests a group of rays in one register.
macro_rules! x86_kernels {
    ($($level:ty: $ray_lanes:literal, $box_hits:path, $triangle:path;)*) => {$(
        #[cfg(target_arch = "x86_64")]
        impl Kernels for $level {
            const RAY_LANES: usize = $ray_lanes;

            #[inline(always)]
            fn wide_node_hits(self, node: &WideNode, ray: &WideRay) -> (u32, [f32; 8]) {
                // SAFETY: a value of this type exists only on a CPU with AVX2 (see the type).
                unsafe { avx2::wide_node_hits_avx2(node, ray) }
            }

            #[inline(always)]
            fn lanes_box_hits(self, rays: &LaneRays, planes: &BoxPlanes, from: usize) -> u32 {
                // SAFETY: as for `wide_node_hits`; the AVX-512 kernels are called only from
                // `Avx512Groups`, whose values exist only on a CPU with AVX-512.
                unsafe { $box_hits(rays, planes, from) }
            }

            #[inline(always)]
            fn lanes_triangle(
                self,
                rays: &LaneTriangleRays,
                vertices: &[[f32; 3]; 3],
                index: u32,
                from: usize,
                active: u32,
                best: &mut LaneHits,
            ) -> u32 {
                // SAFETY: as for `lanes_box_hits`.
                unsafe { $triangle(rays, vertices, index, from, active, best) }
            }

            #[inline(always)]
            fn surface_points(self, lanes: &SurfaceLanes) -> SurfacePoints {
                // SAFETY: as for `wide_node_hits`.
                unsafe { avx2::surface_points_avx2(lanes) }
            }

            #[inline(always)]
            fn towards_lanes(self, points: &PointLanes, to: Vec3) -> TowardsLanes {
                // SAFETY: as for `wide_node_hits`.
                unsafe { avx2::towards_lanes_avx2(points, to) }
            }

            #[inline(always)]
            fn normalize_lanes(self, v: &PointLanes) -> (PointLanes, u32) {
                // SAFETY: as for `wide_node_hits`.
                unsafe { avx2::normalize_lanes_avx2(v) }
            }

            #[inline(always)]
            fn prefetch<T: ?Sized>(self, item: &T) {
                avx2::prefetch(item)
            }

            #[inline(always)]
            fn groups<W: SimdWork>(self, work: W) -> W::Output {
                self.run_groups(work)
            }

            #[inline(always)]
            fn apart<W: SimdWork>(self, work: W) -> W::Output {
                // SAFETY: as for `wide_node_hits`; the function enables the AVX2 features.
                unsafe { x86::run_avx2(self.outside_groups(), work) }
            }
        }
    )*};
}
x86_kernels!(
    Avx2: 8, avx2::lanes_box_hits_avx2, avx2::lanes_triangle_avx2;
    Avx512Groups: 16, avx512::lanes_box_hits_avx512, avx512::lanes_triangle_avx512;
);

/// The eight lanes of an AVX register as an array.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn to_lanes(v: std::arch::x86_64::__m256) -> [f32; 8] {
    // SAFETY: both are 32 bytes of eight f32s, and every bit pattern is valid for both.
    unsafe { std::mem::transmute(v) }
}

/// An array as the eight lanes of an AVX register.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn from_lanes(lanes: [f32; 8]) -> std::arch::x86_64::__m256 {
    // SAFETY: as for `to_lanes`.
    unsafe { std::mem::transmute(lanes) }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Avx2, Avx512Groups, SimdWork};

    /// Whether the CPU reports every one of the features.
    macro_rules! detected {
        ($($feature:tt),*) => { true $(&& std::arch::is_x86_feature_detected!($feature))* };
    }

    pub fn has_avx2() -> bool {
        detected!(
            "avx2", "avx", "fma", "bmi1", "bmi2", "lzcnt", "popcnt", "sse4.2"
        )
    }

    pub fn has_avx512() -> bool {
        detected!("avx512f", "avx512vl", "avx512bw", "avx512dq", "avx512cd")
    }

    /// `work` compiled for x86-64-v3 with `kernels`: at the AVX2 level, and at the AVX-512
    /// level outside the packet traversals ([`run_avx512_groups`]), whose sphere tests' lane
    /// loops compiled for AVX-512 ran slower (docs/performance.md). Caller: the CPU has what
    /// [`has_avx2`] checks (which an [`Avx2`] proves). Never inlined, so that each work is one
    /// function however many callers it has.
    #[inline(never)]
    #[target_feature(enable = "avx2,avx,fma,bmi1,bmi2,lzcnt,popcnt,sse4.2")]
    pub unsafe fn run_avx2<W: SimdWork>(kernels: Avx2, work: W) -> W::Output {
        work.run(kernels)
    }

    /// `work` compiled for x86-64-v4, with the AVX-512 group tests inlined: the packet
    /// traversals. Caller: the CPU has what [`has_avx2`] and [`has_avx512`] check.
    #[inline(never)]
    #[target_feature(
        enable = "avx2,avx,fma,bmi1,bmi2,lzcnt,popcnt,sse4.2,avx512f,avx512vl,avx512bw,avx512dq,avx512cd"
    )]
    pub unsafe fn run_avx512_groups<W: SimdWork>(work: W) -> W::Output {
        work.run(Avx512Groups { _proof: () })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn portable_is_always_supported_and_forced_levels_are_checked() {
        assert!(Simd::supported().contains(&Simd::PORTABLE));
        for level in Level::ALL {
            assert_eq!(Simd::new(level).is_some(), level.is_supported());
        }
        assert!(Simd::fastest().level().is_supported());
    }
}
