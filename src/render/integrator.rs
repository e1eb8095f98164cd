//! From a camera ray to a color: the closest hit, the surface there (flat, smooth or Gouraud
//! normals, facing the viewer), and the shader, with shadow rays for visibility. The rays of a
//! block are shaded together: the shader's terms are kept while each light's shadow rays from
//! all the block's hits are traced as one packet, then summed in the shader's order, so a
//! pixel's color is the one it gets shaded alone.

use glam::Vec3;

use super::{Camera, RenderOptions, Trace};
use crate::geometry::{
    Bundle, Geometry, Hit, HitKind, PacketLanes, Ray, SPHERE_LANES, Shading, SurfaceLanes,
    inset_from_edges, offset_distance, offset_ray_origin, shadow_terminator_origin,
};
use crate::scene::Scene;
use crate::shade::{
    ColorMaps, Light, LightSample, LightTerm, Material, POINT_LANES, PointLanes, SampleLanes,
    ShadingLanes, ShadingTerms, ShadingVertex, TowardsLanes, reflected_lanes, shade_gouraud_terms,
    shade_terms,
};
use crate::simd::{Kernels, Portable, SimdWork};

/// Rays traced, for statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Camera (primary) rays.
    pub camera: u64,
    /// Shadow rays.
    pub shadow: u64,
}

impl std::ops::AddAssign for RayCounts {
    fn add_assign(&mut self, o: Self) {
        self.camera += o.camera;
        self.shadow += o.shadow;
    }
}

/// Shadow rays to point and spot lights end this fraction (2⁻¹⁶) of the distance short of the
/// light, so a light lying on a surface is not shadowed by that surface.
const SHADOW_RAY_SHORTENING: f32 = 1.0 / 65_536.0;

/// Everything a ray needs to find its color, with the traversal kernels `K` of one instruction
/// set level.
pub(super) struct Integrator<'a, K = Portable> {
    /// The scene: materials, lights, background, meshes' normals.
    pub scene: &'a Scene,
    /// Its geometry.
    pub geometry: &'a Geometry,
    /// The camera, for view vectors at Gouraud vertices.
    pub camera: Camera,
    /// Whether smooth and Gouraud meshes start shadow rays from Hanika's lifted point.
    terminator_fix: bool,
    /// How much of the work to do.
    trace: Trace,
    kernels: K,
}

/// What becomes of a hit's shading terms: summed at once, with a shadow ray per light
/// ([`Now`]), or kept for the block's shadow packets ([`Later`]).
trait HitTerms {
    /// The ambient term.
    fn ambient(&mut self, color: Vec3);
    /// A light's term at `surface`.
    fn light<K: Kernels>(&mut self, integrator: &Integrator<K>, surface: &Surface, term: LightTerm);
    /// What light `index`, `light`, delivers at the hit's shading `point` (see
    /// [`ShadingTerms::light_sample`]).
    fn light_sample(&mut self, index: usize, light: &Light, point: Vec3) -> Option<LightSample>;
}

/// The shader's [`ShadingTerms`] at one surface (a struct rather than a closure, so that it is
/// compiled at the integrator's instruction set level).
struct AtSurface<'a, 's, K, T> {
    integrator: &'a Integrator<'s, K>,
    surface: &'a Surface<'s>,
    terms: &'a mut T,
}

impl<K: Kernels, T: HitTerms> ShadingTerms for AtSurface<'_, '_, K, T> {
    #[inline(always)]
    fn ambient(&mut self, color: Vec3) {
        self.terms.ambient(color);
    }

    #[inline(always)]
    fn light(&mut self, term: LightTerm) {
        self.terms.light(self.integrator, self.surface, term);
    }

    #[inline(always)]
    fn light_sample(&mut self, index: usize, light: &Light, point: Vec3) -> Option<LightSample> {
        self.terms.light_sample(index, light, point)
    }
}

/// Groups of [`POINT_LANES`] rays in a block.
const POINT_GROUPS: usize = crate::geometry::PACKET / POINT_LANES;

/// The direction and distance from each hit point of a block to one light, by position in the
/// block (see [`Integrator::aim_at_lights`]).
type Aims = [AimLanes; POINT_GROUPS];

/// The directions and distances from [`POINT_LANES`] hit points to one light, and the light's
/// falloff factor at each distance.
#[derive(Clone, Copy, Debug, Default)]
struct AimLanes {
    towards: TowardsLanes,
    falloff: [f32; POINT_LANES],
}

/// What a light delivers at hit `ray`'s shading `point`: from the direction, distance and
/// falloff found ahead in `aims` (light by light, none for a light without a position), else
/// [`Light::illuminate`].
#[inline(always)]
fn aimed_sample(
    aims: &[Option<Aims>],
    ray: usize,
    index: usize,
    light: &Light,
    point: Vec3,
) -> Option<LightSample> {
    match aims.get(index) {
        Some(Some(aims)) => {
            let (group, lane) = (&aims[ray / POINT_LANES], ray % POINT_LANES);
            let (direction, distance) = group.towards.lane(lane)?;
            light.arriving_with_falloff(direction, distance, group.falloff[lane])
        }
        _ => light.illuminate(point),
    }
}

/// The color summed as the terms come, each light's times its shadow ray's visibility; `ray`
/// is the hit's position in its block, whose directions to the lights are `aims` (see
/// [`aimed_sample`]).
struct Now<'c> {
    color: Vec3,
    counts: &'c mut RayCounts,
    ray: usize,
    aims: &'c [Option<Aims>],
}

impl HitTerms for Now<'_> {
    #[inline(always)]
    fn ambient(&mut self, color: Vec3) {
        self.color = color;
    }

    #[inline(always)]
    fn light<K: Kernels>(
        &mut self,
        integrator: &Integrator<K>,
        surface: &Surface,
        term: LightTerm,
    ) {
        let v = integrator.visibility(surface, term.direction, term.distance, self.counts);
        if v > 0.0 {
            self.color += v * term.contribution;
        }
    }

    #[inline(always)]
    fn light_sample(&mut self, index: usize, light: &Light, point: Vec3) -> Option<LightSample> {
        aimed_sample(self.aims, self.ray, index, light, point)
    }
}

/// One light's terms of a block's rays, in ray order, waiting for their shadow rays: one packet.
/// Arrays of a block's size with a count, since a block has at most one term per light and
/// ray, rather than vectors whose every push checks their capacity.
struct LightTerms {
    /// How many terms there are.
    len: usize,
    /// Each term's ray (its position in the block) and contribution.
    terms: [(u32, Vec3); crate::geometry::PACKET],
    /// Each term's shadow ray.
    shadows: [Ray; crate::geometry::PACKET],
}

impl Default for LightTerms {
    fn default() -> Self {
        Self {
            len: 0,
            terms: [(0, Vec3::ZERO); crate::geometry::PACKET],
            shadows: [Ray::UNUSED; crate::geometry::PACKET],
        }
    }
}

impl LightTerms {
    /// Adds the term `contribution` of the block's ray `ray`, seen along `shadow`.
    #[inline(always)]
    fn push(&mut self, ray: u32, contribution: Vec3, shadow: Ray) {
        self.terms[self.len] = (ray, contribution);
        self.shadows[self.len] = shadow;
        self.len += 1;
    }
}

/// What shading a block needs besides its rays, kept from block to block so that it allocates
/// once: the terms of each light (light after light, so that each light's shadow rays are one
/// packet as they come, and each ray's terms are still summed in the lights' order), and what
/// is found for all of the block's hits before they are shaded.
pub(super) struct BlockShading {
    lights: Vec<LightTerms>,
    ahead: Ahead,
    aims: Vec<Option<Aims>>,
}

impl Default for BlockShading {
    fn default() -> Self {
        Self {
            lights: Vec::new(),
            ahead: [(Vec3::ZERO, Vec3::ZERO); crate::geometry::PACKET],
            aims: Vec::new(),
        }
    }
}

/// One ray's terms into the block: the ambient term as its color, the lights' terms pending;
/// the hit's directions to the lights are in `aims` (see [`aimed_sample`]).
struct Later<'b> {
    ray: usize,
    colors: &'b mut [(Vec3, u32)],
    lights: &'b mut [LightTerms],
    aims: &'b [Option<Aims>],
}

impl HitTerms for Later<'_> {
    #[inline(always)]
    fn ambient(&mut self, color: Vec3) {
        self.colors[self.ray].0 = color;
    }

    #[inline(always)]
    fn light<K: Kernels>(&mut self, _: &Integrator<K>, surface: &Surface, term: LightTerm) {
        self.lights[term.light].push(
            self.ray as u32,
            term.contribution,
            surface.shadow.ray(term.direction, term.distance),
        );
    }

    #[inline(always)]
    fn light_sample(&mut self, index: usize, light: &Light, point: Vec3) -> Option<LightSample> {
        aimed_sample(self.aims, self.ray, index, light, point)
    }
}

/// What the shading of each hit of a block needs that was found for all of them ahead, by
/// position in the block: a sphere hit's point re-projected onto the sphere and the outward
/// normal there ([`Integrator::project_sphere_hits`]), a triangle hit's unit geometric normal
/// and, on a Phong-shaded mesh, its unit shading normal ([`Integrator::orient_triangle_hits`]).
/// Entries of misses mean nothing.
type Ahead = [(Vec3, Vec3); crate::geometry::PACKET];

/// The surface where a camera ray hit: what the shader and the shadow rays need.
struct Surface<'a> {
    /// The hit point.
    point: Vec3,
    /// Unit shading normal, facing the viewer.
    normal: Vec3,
    /// Where its shadow rays start.
    shadow: ShadowStart,
    /// The material there.
    material: &'a Material,
    /// Gouraud triangles: which triangle, and its vertices' shading ([`GouraudHit`]).
    gouraud: Option<GouraudHit>,
}

/// Where a surface's shadow rays start, and how far they must be moved off it (see
/// [`ShadowStart::ray`]).
#[derive(Clone, Copy, Debug, Default)]
struct ShadowStart {
    /// Unit geometric normal, facing the viewer: shadow rays leave along it.
    geometric_normal: Vec3,
    /// Where shadow rays start before the offset (Hanika's lifted point on smooth meshes).
    origin: Vec3,
    /// The largest coordinate the hit point was computed from, which bounds its error.
    magnitude: f32,
}

impl ShadowStart {
    /// The shadow ray towards the light along unit `direction`, `distance` away: from the
    /// offset origin on the light's side, ending just short of the light.
    #[inline(always)]
    fn ray(&self, direction: Vec3, distance: f32) -> Ray {
        let ng = self.geometric_normal;
        let side = if ng.dot(direction) >= 0.0 { ng } else { -ng };
        let start = offset_ray_origin(self.origin, side, self.magnitude);
        let tmax = if distance.is_finite() {
            distance * (1.0 - SHADOW_RAY_SHORTENING)
        } else {
            f32::INFINITY
        };
        Ray::new(start, direction, tmax)
    }
}

/// The [`ShadowStart`]s of [`POINT_LANES`] surfaces, component by component, with how far
/// each origin is moved off its surface.
#[derive(Clone, Copy, Debug, Default)]
struct ShadowStartLanes {
    geometric_normal: PointLanes,
    origin: PointLanes,
    offset: [f32; POINT_LANES],
}

impl ShadowStartLanes {
    /// Puts `start` into lane `l`.
    #[inline(always)]
    fn set(&mut self, l: usize, start: &ShadowStart) {
        for axis in 0..3 {
            self.geometric_normal[axis][l] = start.geometric_normal[axis];
            self.origin[axis][l] = start.origin[axis];
        }
        self.offset[l] = offset_distance(start.origin, start.magnitude);
    }

    /// Each lane's [`ShadowStart::ray`] towards one light's `samples`: the origins and interval
    /// ends (the directions are the samples').
    #[inline(always)]
    // The lane index runs over several arrays at once.
    #[allow(clippy::needless_range_loop)]
    fn rays(&self, samples: &SampleLanes) -> (PointLanes, [f32; POINT_LANES]) {
        let (n, d) = (&self.geometric_normal, &samples.direction);
        let mut origin = [[0.0; POINT_LANES]; 3];
        let mut tmax = [0.0; POINT_LANES];
        for l in 0..POINT_LANES {
            let facing = n[0][l] * d[0][l] + n[1][l] * d[1][l] + n[2][l] * d[2][l] >= 0.0;
            for axis in 0..3 {
                let side = if facing { n[axis][l] } else { -n[axis][l] };
                origin[axis][l] = self.origin[axis][l] + side * self.offset[l];
            }
            let distance = samples.distance[l];
            tmax[l] = if distance.is_finite() {
                distance * (1.0 - SHADOW_RAY_SHORTENING)
            } else {
                f32::INFINITY
            };
        }
        (origin, tmax)
    }
}

/// A hit on a Gouraud-shaded triangle: the triangle's BVH position, the sign that turns its
/// vertex normals to the viewer's side, and the hit's barycentric weights. The vertices are
/// set up only when the terms are asked for ([`Integrator::gouraud_vertices`]): carried in
/// every [`Surface`], they made it a copy of some 190 bytes per hit.
#[derive(Clone, Copy)]
struct GouraudHit {
    index: u32,
    sign: f32,
    weights: [f32; 3],
}

impl<'a> Integrator<'a> {
    /// The integrator for a render of `scene` through `camera`.
    pub fn new(
        scene: &'a Scene,
        geometry: &'a Geometry,
        camera: Camera,
        options: &RenderOptions,
    ) -> Self {
        Self {
            scene,
            geometry,
            camera,
            terminator_fix: options.terminator_fix,
            trace: options.trace,
            kernels: Portable,
        }
    }

    /// The same integrator with `kernels`.
    #[inline(always)]
    pub fn with_kernels<L: Kernels>(&self, kernels: L) -> Integrator<'a, L> {
        Integrator {
            scene: self.scene,
            geometry: self.geometry,
            camera: self.camera,
            terminator_fix: self.terminator_fix,
            trace: self.trace,
            kernels,
        }
    }
}

impl<K: Kernels> Integrator<'_, K> {
    /// The kernels of its instruction set level.
    #[inline(always)]
    pub fn kernels(&self) -> K {
        self.kernels
    }

    /// The color seen along `ray` and which object it hit: 0 for none, then spheres (by BVH
    /// position) and meshes (by scene position) numbered from 1. A camera ray of a [`Bundle`]
    /// tests only the bundle's primitives (the same hit, see
    /// [`Geometry::closest_hit_in_bundle`]).
    #[inline(always)]
    pub fn trace_object(
        &self,
        ray: &Ray,
        bundle: Option<&Bundle>,
        counts: &mut RayCounts,
    ) -> (Vec3, u32) {
        let hit = self.geometry.camera_ray_hit_with(self.kernels, ray, bundle);
        self.color_of(ray, hit, counts)
    }

    /// The color seen along the camera ray `ray` whose nearest hit is `hit`, and which object
    /// that is (see [`Integrator::trace_object`]).
    #[inline(always)]
    pub fn color_of(&self, ray: &Ray, hit: Option<Hit>, counts: &mut RayCounts) -> (Vec3, u32) {
        self.color_ahead(ray, hit, None, (0, &[]), counts)
    }

    /// [`Integrator::color_of`], with the hit's [`Ahead`] vectors when they are already known,
    /// and its position in its block with the block's directions to the lights (see
    /// [`aimed_sample`]).
    #[inline(always)]
    fn color_ahead(
        &self,
        ray: &Ray,
        hit: Option<Hit>,
        ahead: Option<(Vec3, Vec3)>,
        (position, aims): (usize, &[Option<Aims>]),
        counts: &mut RayCounts,
    ) -> (Vec3, u32) {
        counts.camera += 1;
        let Some(hit) = hit else {
            return (self.scene.background, 0);
        };
        let color = match self.trace {
            Trace::HitsOnly => Vec3::ONE,
            Trace::Full | Trace::NoShadowRays => {
                let mut terms = Now {
                    color: Vec3::ZERO,
                    counts,
                    ray: position,
                    aims,
                };
                self.shade_hit(ray, hit, ahead, &mut terms);
                terms.color
            }
        };
        (color, self.object(hit))
    }

    /// [`Integrator::color_of`] for each of a block's camera `rays` (at most
    /// [`crate::geometry::PACKET`]) with their nearest `hits`, into `colors`: the shadow rays
    /// towards each light from all the block's hits are traced as one packet (where the
    /// geometry has packets pay, see [`Geometry::shadow_packets_pay`]).
    #[inline(always)]
    pub fn block_colors(
        &self,
        rays: &[Ray],
        hits: &[Option<Hit>],
        colors: &mut [(Vec3, u32)],
        counts: &mut RayCounts,
        shading: &mut BlockShading,
        lanes: &mut PacketLanes,
    ) {
        self.prefetch_surfaces(hits);
        let ahead = &mut shading.ahead;
        self.project_sphere_hits(rays, hits, ahead);
        self.orient_triangle_hits(rays, hits, ahead);
        // Keeping the terms costs about as much per shadow ray as a ray through a BVH of one
        // node: only where packets can pay.
        let packets = self.traces_shadow_rays() && self.geometry.shadow_packets_pay();
        // Where each light's term traces its shadow ray at once, that traversal hides the
        // latency that aiming ahead would save, and aiming costs more than it gains.
        if packets || !self.traces_shadow_rays() {
            self.aim_at_lights(hits, ahead, &mut shading.aims);
        } else {
            shading.aims.clear();
        }
        let aims = &shading.aims[..];
        // Without shadow rays every term is added at once, which the lanes can do too.
        let unshadowed = !self.traces_shadow_rays() && self.trace != Trace::HitsOnly;
        if !packets && !unshadowed {
            for k in 0..rays.len() {
                let ray = &rays[k];
                colors[k] = self.color_ahead(ray, hits[k], Some(ahead[k]), (k, aims), counts);
            }
            return;
        }
        if packets {
            shading
                .lights
                .resize_with(self.scene.lights.len(), LightTerms::default);
            for light in &mut shading.lights {
                light.len = 0;
            }
        }
        for start in (0..rays.len()).step_by(POINT_LANES) {
            let group = start..(start + POINT_LANES).min(rays.len());
            let lights = packets.then_some(&mut shading.lights[..]);
            if self.shade_group_in_lanes(rays, hits, group.clone(), ahead, aims, colors, lights) {
                counts.camera += group.len() as u64;
                continue;
            }
            if !packets {
                for k in group {
                    let ray = &rays[k];
                    colors[k] = self.color_ahead(ray, hits[k], Some(ahead[k]), (k, aims), counts);
                }
                continue;
            }
            counts.camera += group.len() as u64;
            for k in group {
                let Some(hit) = hits[k] else {
                    colors[k] = (self.scene.background, 0);
                    continue;
                };
                colors[k].1 = self.object(hit);
                let mut terms = Later {
                    ray: k,
                    colors,
                    lights: &mut shading.lights,
                    aims,
                };
                self.shade_hit(&rays[k], hit, Some(ahead[k]), &mut terms);
            }
        }
        if !packets {
            return;
        }
        // Each light's shadow rays as one packet (at most one a ray), then its visible terms
        // onto their rays.
        let mut occluded = [false; crate::geometry::PACKET];
        for light in &shading.lights {
            let n = light.len;
            counts.shadow += n as u64;
            self.geometry.packet_occluded_with(
                self.kernels,
                &light.shadows[..n],
                &mut occluded[..n],
                lanes,
            );
            for (&blocked, &(ray, contribution)) in occluded[..n].iter().zip(&light.terms[..n]) {
                if !blocked {
                    colors[ray as usize].0 += contribution;
                }
            }
        }
    }

    /// The terms of the hits of `group`, one group of [`POINT_LANES`] positions in the block
    /// (of `rays`, `hits`, their [`Ahead`] vectors and the block's `aims`), shaded in lanes
    /// into `colors` and each light's terms and shadow rays in `lights`: to the bit what
    /// [`Integrator::shade_hit`] gives each of them into [`Later`] (see [`reflected_lanes`]),
    /// in the same order. Without `lights`, where no shadow rays are traced, each term is
    /// added at once, as [`Now`] adds it. Only where the lanes take every hit of the group (no
    /// Gouraud vertices) and every light with a position has its aims; false, with nothing
    /// written, otherwise.
    #[inline(always)]
    // Lane and position indices run over several arrays at once.
    #[allow(clippy::needless_range_loop, clippy::too_many_arguments)]
    fn shade_group_in_lanes(
        &self,
        rays: &[Ray],
        hits: &[Option<Hit>],
        group: std::ops::Range<usize>,
        ahead: &Ahead,
        aims: &[Option<Aims>],
        colors: &mut [(Vec3, u32)],
        mut lights: Option<&mut [LightTerms]>,
    ) -> bool {
        let scene = self.scene;
        for (i, light) in scene.lights.iter().enumerate() {
            if light.position().is_some() && !matches!(aims.get(i), Some(Some(_))) {
                return false;
            }
        }
        let mut lanes = ShadingLanes::default();
        let mut starts = ShadowStartLanes::default();
        let mut shaded = 0u32;
        // The group's ambient terms and objects, written only once every hit is known to fit.
        let mut first = [(scene.background, 0); POINT_LANES];
        // Anisotropic lobes that read no texture: their tangents projected off the normal wait
        // in the lanes and are made unit there after the loop (one at a time, each square root
        // and division held up the hit's shading).
        let mut oriented = 0u32;
        for (l, k) in group.clone().enumerate() {
            let Some(hit) = hits[k] else {
                continue;
            };
            let ray = &rays[k];
            let (surface, outward) = self.surface(ray, hit, Some(ahead[k]));
            if surface.gouraud.is_some() {
                return false;
            }
            first[l].1 = self.object(hit);
            let material = surface.material;
            if !material.maps.any() {
                first[l].0 = material.ka * scene.ambient;
                lanes.set(l, surface.normal, -ray.direction, material);
            } else if material.maps.reads_uv() {
                let (material, normal, tangent) = self.textured(&surface, hit, outward);
                first[l].0 = material.ka * scene.ambient;
                lanes.set_oriented(l, normal, tangent, -ray.direction, &material);
            } else {
                // What `textured` gives without textures or a bump map: the material and
                // normal as they are, and an anisotropic lobe's tangent made unit below.
                first[l].0 = material.ka * scene.ambient;
                lanes.set(l, surface.normal, -ray.direction, material);
                if let Some(pv) = material.anisotropic_exponent() {
                    let (_, [along_u, _]) = self.parameterization(hit, outward, &material.maps);
                    let tangent = in_tangent_plane(along_u, surface.normal);
                    for axis in 0..3 {
                        lanes.tangent[axis][l] = tangent[axis];
                    }
                    lanes.exponent_v[l] = pv;
                    oriented |= 1 << l;
                }
            }
            starts.set(l, &surface.shadow);
            shaded |= 1 << l;
        }
        if oriented != 0 {
            // `try_normalize`'s operations: the lanes it gives none stay isotropic.
            let (unit, valid) = self.kernels.normalize_lanes(&lanes.tangent);
            for l in 0..POINT_LANES {
                if (oriented & valid) >> l & 1 != 0 {
                    let tangent = Vec3::new(unit[0][l], unit[1][l], unit[2][l]);
                    lanes.orient(l, tangent, lanes.exponent_v[l]);
                }
            }
        }
        colors[group.clone()].copy_from_slice(&first[..group.len()]);
        let group_index = group.start / POINT_LANES;
        for (i, light) in scene.lights.iter().enumerate() {
            let samples = match aims.get(i) {
                Some(Some(aim)) => {
                    let aim = &aim[group_index];
                    light.arriving_lanes(&aim.towards, &aim.falloff)
                }
                // A directional light, which reads neither.
                _ => light.arriving_lanes(&TowardsLanes::default(), &[1.0; POINT_LANES]),
            };
            let (contributions, terms) = reflected_lanes(&lanes, &samples);
            let terms = terms & shaded;
            if terms == 0 {
                continue;
            }
            let lane = |v: &PointLanes, l: usize| Vec3::new(v[0][l], v[1][l], v[2][l]);
            let Some(lights) = lights.as_deref_mut() else {
                for l in 0..group.len() {
                    if (terms >> l) & 1 != 0 {
                        colors[group.start + l].0 += lane(&contributions, l);
                    }
                }
                continue;
            };
            let (origins, tmax) = starts.rays(&samples);
            let list = &mut lights[i];
            for l in 0..group.len() {
                if (terms >> l) & 1 == 0 {
                    continue;
                }
                let (origin, direction) = (lane(&origins, l), lane(&samples.direction, l));
                list.push(
                    (group.start + l) as u32,
                    lane(&contributions, l),
                    Ray::new(origin, direction, tmax[l]),
                );
            }
        }
        true
    }

    /// Each sphere hit among `hits` (of `rays`) re-projected onto its sphere, with the outward
    /// normal there, into `ahead`, [`SPHERE_LANES`] hits at a time: one hit's square root
    /// and division would hold up all of its shading, while the lanes' are in flight together.
    /// All the block's lanes are written before the first is read: a vector load of lanes
    /// stored one by one just before waits for those stores to reach the cache.
    #[inline(always)]
    fn project_sphere_hits(&self, rays: &[Ray], hits: &[Option<Hit>], ahead: &mut Ahead) {
        if self.geometry.counts().0 == 0 {
            return;
        }
        const GROUPS: usize = crate::geometry::PACKET / SPHERE_LANES;
        // Lanes past the last hit are zero; their answers go nowhere.
        let mut lanes = [SurfaceLanes {
            center: [[0.0; SPHERE_LANES]; 3],
            near: [[0.0; SPHERE_LANES]; 3],
            radius: [0.0; SPHERE_LANES],
        }; GROUPS];
        let mut at = [0usize; crate::geometry::PACKET];
        let mut n = 0;
        for k in 0..hits.len() {
            let Some(Hit {
                t,
                kind: HitKind::Sphere(index),
            }) = hits[k]
            else {
                continue;
            };
            let sphere = self.geometry.sphere(index);
            let near = rays[k].at(t);
            let (group, l) = (&mut lanes[n / SPHERE_LANES], n % SPHERE_LANES);
            for axis in 0..3 {
                group.center[axis][l] = sphere.center[axis];
                group.near[axis][l] = near[axis];
            }
            group.radius[l] = sphere.radius;
            at[n] = k;
            n += 1;
        }
        for (group, at) in lanes.iter().zip(at[..n].chunks(SPHERE_LANES)) {
            let surfaces = self.kernels.surface_points(group);
            for (l, &k) in at.iter().enumerate() {
                ahead[k] = surfaces.lane(l);
            }
        }
    }

    /// Each triangle hit's unit geometric normal among `hits` (of `rays`), and on Phong-shaded
    /// meshes its unit shading normal (the vertex normals interpolated on the viewer's side),
    /// into `ahead`, [`POINT_LANES`] hits at a time: as the sphere hits' projection, so that
    /// one hit's square root and division do not hold up its shading.
    #[inline(always)]
    // Group and lane indices run over several arrays at once.
    #[allow(clippy::needless_range_loop)]
    fn orient_triangle_hits(&self, rays: &[Ray], hits: &[Option<Hit>], ahead: &mut Ahead) {
        if self.geometry.counts().1 == 0 {
            return;
        }
        // Lanes of other hits keep zeros; their answers are never read.
        let mut raw = [[[0.0; POINT_LANES]; 3]; POINT_GROUPS];
        let mut triangles = 0u64;
        for k in 0..hits.len() {
            let Some(Hit {
                kind: HitKind::Triangle { index, .. },
                ..
            }) = hits[k]
            else {
                continue;
            };
            let n = self.geometry.triangle(index).0.normal();
            for axis in 0..3 {
                raw[k / POINT_LANES][axis][k % POINT_LANES] = n[axis];
            }
            triangles |= 1 << k;
        }
        if triangles == 0 {
            return;
        }
        let mut smooth = [[[0.0; POINT_LANES]; 3]; POINT_GROUPS];
        let mut smooth_hits = 0u64;
        for g in 0..hits.len().div_ceil(POINT_LANES) {
            if (triangles >> (g * POINT_LANES)) & 0xff == 0 {
                continue;
            }
            let (unit, _) = self.kernels.normalize_lanes(&raw[g]);
            for l in 0..POINT_LANES {
                let k = g * POINT_LANES + l;
                if (triangles >> k) & 1 == 0 {
                    continue;
                }
                let ng = Vec3::new(unit[0][l], unit[1][l], unit[2][l]);
                ahead[k].0 = ng;
                let Some(Hit {
                    kind: HitKind::Triangle { index, b1, b2 },
                    ..
                }) = hits[k]
                else {
                    continue;
                };
                let info = self.geometry.triangle_info(index);
                let mesh = &self.scene.meshes[info.mesh as usize];
                if mesh.shading != Shading::Smooth {
                    continue;
                }
                let sign = facing_sign(ng, -rays[k].direction);
                let normals = signed_normals(mesh, info.face, sign);
                let n = interpolated(normals, barycentric_weights(b1, b2));
                for axis in 0..3 {
                    smooth[g][axis][l] = n[axis];
                }
                smooth_hits |= 1 << k;
            }
        }
        for g in 0..hits.len().div_ceil(POINT_LANES) {
            let lanes = (smooth_hits >> (g * POINT_LANES)) as u32 & 0xff;
            if lanes == 0 {
                continue;
            }
            let (unit, valid) = self.kernels.normalize_lanes(&smooth[g]);
            for l in 0..POINT_LANES {
                if (lanes >> l) & 1 == 0 {
                    continue;
                }
                let k = g * POINT_LANES + l;
                // `normalize_or`'s fallback: the geometric normal on the viewer's side.
                let ng = ahead[k].0;
                ahead[k].1 = if (valid >> l) & 1 != 0 {
                    Vec3::new(unit[0][l], unit[1][l], unit[2][l])
                } else {
                    facing_sign(ng, -rays[k].direction) * ng
                };
            }
        }
    }

    /// The direction and distance from each of `hits`' shading points (spheres' at their
    /// re-projected points in `ahead`) to each light with a position, [`POINT_LANES`] hits at
    /// a time, into `aims` (light by light; none for directional lights, and none at all
    /// without lights that have a position). The square root and divisions of one hit would
    /// hold up all of its shading; the lanes' are in flight together.
    #[inline(always)]
    fn aim_at_lights(&self, hits: &[Option<Hit>], ahead: &Ahead, aims: &mut Vec<Option<Aims>>) {
        let lights = &self.scene.lights;
        let mut positioned = false;
        for light in lights {
            positioned |= light.position().is_some();
        }
        if !positioned {
            aims.clear();
            return;
        }
        // Lanes of misses keep zeros; their answers are never asked for.
        let mut points = [[[0.0; POINT_LANES]; 3]; POINT_GROUPS];
        for k in 0..hits.len() {
            let point = match hits[k] {
                None => continue,
                Some(Hit {
                    kind: HitKind::Sphere(_),
                    ..
                }) => ahead[k].0,
                Some(Hit {
                    kind: HitKind::Triangle { index, b1, b2 },
                    ..
                }) => self.geometry.triangle(index).0.point(b1, b2),
            };
            let (group, lane) = (k / POINT_LANES, k % POINT_LANES);
            for axis in 0..3 {
                points[group][axis][lane] = point[axis];
            }
        }
        let groups = hits.len().div_ceil(POINT_LANES);
        aims.resize(lights.len(), None);
        for i in 0..lights.len() {
            let Some(position) = lights[i].position() else {
                aims[i] = None;
                continue;
            };
            let falloff = lights[i].falloff();
            let aim = aims[i].get_or_insert([AimLanes::default(); POINT_GROUPS]);
            for g in 0..groups {
                let towards = self.kernels.towards_lanes(&points[g], position);
                // The falloff's divisions of a group side by side, not one in each hit's shading.
                let factors = falloff.factor_lanes(&towards.distance);
                aim[g] = AimLanes {
                    towards,
                    falloff: factors,
                };
            }
        }
    }

    /// Asks the CPU for what shading the triangle `hits` reads from the meshes: each triangle's
    /// mesh and face, then the face's vertex indices, then its vertex normals, each step over
    /// the whole block, so that on a mesh larger than the caches the block's misses overlap
    /// instead of following one another hit by hit. Only for meshes larger than the caches.
    #[inline(always)]
    fn prefetch_surfaces(&self, hits: &[Option<Hit>]) {
        if !self.geometry.mesh_data_outgrows_cache() {
            return;
        }
        let (kernels, geometry, meshes) = (self.kernels, self.geometry, &self.scene.meshes);
        for hit in hits {
            if let Some(index) = triangle_index(hit) {
                geometry.prefetch_triangle_info(kernels, index);
            }
        }
        for hit in hits {
            if let Some(index) = triangle_index(hit) {
                let info = geometry.triangle_info(index);
                kernels.prefetch(&meshes[info.mesh as usize].faces[info.face as usize]);
            }
        }
        for hit in hits {
            if let Some(index) = triangle_index(hit) {
                let info = geometry.triangle_info(index);
                let mesh = &meshes[info.mesh as usize];
                if mesh.shading != Shading::Flat {
                    for i in mesh.faces[info.face as usize] {
                        kernels.prefetch(&mesh.normals[i as usize]);
                    }
                }
            }
        }
    }

    /// Whether visibility takes shadow rays (the scene has shadows and they are traced).
    #[inline(always)]
    fn traces_shadow_rays(&self) -> bool {
        self.scene.shadows && self.trace == Trace::Full
    }

    /// The object number of a hit (see [`Integrator::trace_object`]).
    #[inline(always)]
    fn object(&self, hit: Hit) -> u32 {
        match hit.kind {
            HitKind::Sphere(index) => 1 + index,
            HitKind::Triangle { index, .. } => {
                let (spheres, _) = self.geometry.counts();
                1 + spheres as u32 + self.geometry.triangle_info(index).mesh
            }
        }
    }

    /// The shader's terms at a hit, into `terms`, with the hit's [`Ahead`] vectors when they
    /// are already known.
    #[inline(always)]
    fn shade_hit<T: HitTerms>(
        &self,
        ray: &Ray,
        hit: Hit,
        ahead: Option<(Vec3, Vec3)>,
        terms: &mut T,
    ) {
        let view = -ray.direction;
        let (surface, outward) = self.surface(ray, hit, ahead);
        if surface.material.maps.any() {
            let (material, normal, tangent) = self.textured(&surface, hit, outward);
            let oriented = Some((normal, tangent));
            return self.shade_surface(&surface, oriented, view, &material, terms);
        }
        self.shade_surface(&surface, None, view, surface.material, terms);
    }

    /// The surface where camera `ray` has its nearest `hit` (with the hit's [`Ahead`] vectors
    /// when they are already known), and a sphere hit's outward normal, which its texture
    /// coordinates are found from.
    #[inline(always)]
    fn surface(&self, ray: &Ray, hit: Hit, ahead: Option<(Vec3, Vec3)>) -> (Surface<'_>, Vec3) {
        match hit.kind {
            HitKind::Sphere(index) => {
                let projected = match ahead {
                    Some(projected) => projected,
                    None => self.geometry.sphere(index).surface_point(ray.at(hit.t)),
                };
                (self.sphere_surface(ray, index, projected), projected.1)
            }
            HitKind::Triangle { index, b1, b2 } => (
                self.triangle_surface(-ray.direction, index, (b1, b2), ahead),
                Vec3::ZERO,
            ),
        }
    }

    /// The shader's terms at `surface` with shading normal (and u `tangent`) and `material`,
    /// into `terms`.
    #[inline(always)]
    fn shade_surface<T: HitTerms>(
        &self,
        surface: &Surface,
        oriented: Option<(Vec3, Option<Vec3>)>,
        view: Vec3,
        material: &Material,
        terms: &mut T,
    ) {
        let scene = self.scene;
        let mut at = AtSurface {
            integrator: self,
            surface,
            terms,
        };
        match surface.gouraud {
            Some(gouraud) => shade_gouraud_terms(
                surface.point,
                &self.gouraud_vertices(gouraud),
                gouraud.weights,
                material,
                scene.ambient,
                &scene.lights,
                &mut at,
            ),
            None => {
                let (normal, tangent) = oriented.unwrap_or((surface.normal, None));
                shade_terms(
                    surface.point,
                    normal,
                    tangent,
                    view,
                    material,
                    scene.ambient,
                    &scene.lights,
                    &mut at,
                )
            }
        }
    }

    /// The vertices of a Gouraud `hit`'s triangle to shade: positions, unit normals on the
    /// viewer's side and the view vectors there.
    #[inline(always)]
    fn gouraud_vertices(&self, hit: GouraudHit) -> [ShadingVertex; 3] {
        let (triangle, info) = self.geometry.triangle(hit.index);
        let mesh = &self.scene.meshes[info.mesh as usize];
        let normals = signed_normals(mesh, info.face, hit.sign);
        [0, 1, 2].map(|k| ShadingVertex {
            position: triangle.vertices[k],
            normal: normals[k],
            view: self.camera.view_from(triangle.vertices[k]),
        })
    }

    /// What of `hit`'s parameterization `maps` read: its texture coordinates (for textures and
    /// a bump map) and its tangents ∂p/∂u (for a bump map and an anisotropic lobe) and ∂p/∂v
    /// (for a bump map), each zero where it is not read; `outward` is a sphere hit's outward
    /// unit normal (triangle hits do not read it). A sphere's coordinates take an arc tangent
    /// and an arc cosine, and its ∂p/∂v a square root and two divisions.
    #[inline(always)]
    fn parameterization(
        &self,
        hit: Hit,
        outward: Vec3,
        maps: &ColorMaps,
    ) -> (glam::Vec2, [Vec3; 2]) {
        let uv = maps.reads_uv();
        let along_v = maps.bump.is_some();
        let tangents = along_v || maps.exponent_v.is_some();
        match hit.kind {
            HitKind::Sphere(index) => (
                if uv {
                    sphere_uv(outward)
                } else {
                    glam::Vec2::ZERO
                },
                if tangents {
                    let radius = self.geometry.sphere(index).radius;
                    sphere_tangents(outward, radius, along_v)
                } else {
                    [Vec3::ZERO; 2]
                },
            ),
            HitKind::Triangle { index, b1, b2 } => {
                let (triangle, info) = self.geometry.triangle(index);
                let mesh = &self.scene.meshes[info.mesh as usize];
                let uvs = mesh.face_uvs(info.face as usize);
                let at = if uv {
                    interpolated(uvs, barycentric_weights(b1, b2))
                } else {
                    glam::Vec2::ZERO
                };
                if tangents {
                    (at, triangle_tangents(triangle.vertices, uvs))
                } else {
                    (at, [Vec3::ZERO; 2])
                }
            }
        }
    }

    /// The material at `hit` on `surface`, whose material has textures, a bump map or
    /// anisotropy, with the shading normal and u tangent there (see [`TexturedAt`]; `outward`
    /// is a sphere hit's outward normal): found apart, so that the code for other materials
    /// stays as it was.
    #[inline(always)]
    fn textured(
        &self,
        surface: &Surface,
        hit: Hit,
        outward: Vec3,
    ) -> (Material, Vec3, Option<Vec3>) {
        let (uv, tangents) = self.parameterization(hit, outward, &surface.material.maps);
        self.kernels.apart(TexturedAt {
            material: surface.material,
            textures: &self.scene.textures,
            uv,
            normal: surface.normal,
            tangents,
        })
    }

    /// The surface of sphere `index` where `ray` hit it, at the hit point re-projected onto
    /// the sphere (more accurate than o + t·d) with the outward normal there, `projected`.
    #[inline(always)]
    fn sphere_surface(&self, ray: &Ray, index: u32, projected: (Vec3, Vec3)) -> Surface<'_> {
        let sphere = self.geometry.sphere(index);
        let (point, mut normal) = projected;
        if normal.dot(ray.direction) > 0.0 {
            normal = -normal;
        }
        Surface {
            point,
            normal,
            shadow: ShadowStart {
                geometric_normal: normal,
                origin: point,
                // The f64 re-projection leaves an error of about an ulp of the point itself.
                magnitude: 0.0,
            },
            material: &self.scene.materials[sphere.material as usize],
            gouraud: None,
        }
    }

    /// The surface of triangle `index` at barycentric weights `b1`, `b2`, seen from `view`,
    /// with its unit normals `oriented` when they are already known (see
    /// [`Integrator::orient_triangle_hits`]).
    #[inline(always)]
    fn triangle_surface(
        &self,
        view: Vec3,
        index: u32,
        (b1, b2): (f32, f32),
        oriented: Option<(Vec3, Vec3)>,
    ) -> Surface<'_> {
        let (triangle, info) = self.geometry.triangle(index);
        let mesh = &self.scene.meshes[info.mesh as usize];
        let point = triangle.point(b1, b2);
        let ng = match oriented {
            Some((ng, _)) => ng,
            None => triangle.normal().normalize(),
        };
        let sign = facing_sign(ng, view);
        let geometric_normal = sign * ng;
        let weights = barycentric_weights(b1, b2);
        let inside = inset_from_edges(triangle.vertices, weights, self.geometry.edge_insets(index));
        let mut surface = Surface {
            point,
            normal: geometric_normal,
            shadow: ShadowStart {
                geometric_normal,
                origin: inside,
                magnitude: triangle.magnitude(),
            },
            material: &self.scene.materials[mesh.material as usize],
            gouraud: None,
        };
        if mesh.shading == Shading::Flat {
            return surface;
        }
        let normals = signed_normals(mesh, info.face, sign);
        if self.terminator_fix {
            surface.shadow.origin =
                shadow_terminator_origin(inside, triangle.vertices, normals, weights);
        }
        if mesh.shading == Shading::Gouraud {
            surface.gouraud = Some(GouraudHit {
                index,
                sign,
                weights,
            });
            return surface;
        }
        let normal = match oriented {
            Some((_, normal)) => normal,
            None => interpolated(normals, weights).normalize_or(geometric_normal),
        };
        surface.normal = if normal.dot(view) < 0.0 {
            -normal
        } else {
            normal
        };
        surface
    }

    /// Whether the light along unit `direction`, `distance` away (infinite for directional
    /// lights), reaches `surface`: 1 or 0, by a shadow ray from its offset origin.
    #[inline(always)]
    fn visibility(
        &self,
        surface: &Surface,
        direction: Vec3,
        distance: f32,
        counts: &mut RayCounts,
    ) -> f32 {
        if !self.traces_shadow_rays() {
            return 1.0;
        }
        counts.shadow += 1;
        let shadow_ray = surface.shadow.ray(direction, distance);
        if self.geometry.occluded_with(self.kernels, &shadow_ray) {
            0.0
        } else {
            1.0
        }
    }
}

/// +1 where the unit normal `ng` faces the viewer along `view`, else −1.
#[inline(always)]
fn facing_sign(ng: Vec3, view: Vec3) -> f32 {
    if ng.dot(view) < 0.0 { -1.0 } else { 1.0 }
}

/// The weights of a triangle's vertices at barycentric coordinates `b1`, `b2`.
#[inline(always)]
fn barycentric_weights(b1: f32, b2: f32) -> [f32; 3] {
    [1.0 - b1 - b2, b1, b2]
}

/// The vertex normals of `mesh`'s face `face` times `sign`.
#[inline(always)]
fn signed_normals(mesh: &crate::geometry::Mesh, face: u32, sign: f32) -> [Vec3; 3] {
    let [a, b, c] = mesh.face_normals(face as usize);
    [sign * a, sign * b, sign * c]
}

/// Values at a triangle's vertices (normals or texture coordinates) interpolated with
/// `weights`; normals come out not normalized.
#[inline(always)]
fn interpolated<T>(values: [T; 3], weights: [f32; 3]) -> T
where
    T: Copy + std::ops::Add<Output = T>,
    f32: std::ops::Mul<T, Output = T>,
{
    weights[0] * values[0] + weights[1] * values[1] + weights[2] * values[2]
}

/// The BVH position of the triangle `hit` met, if it met one.
#[inline(always)]
fn triangle_index(hit: &Option<Hit>) -> Option<u32> {
    match hit {
        Some(Hit {
            kind: HitKind::Triangle { index, .. },
            ..
        }) => Some(*index),
        _ => None,
    }
}

/// The latitude-longitude texture coordinates of the point of a sphere with outward unit normal
/// `n`: u = φ/2π with φ = atan2(−z, x) in [0, 2π) (around +y), v = 1 − θ/π with θ = acos(y)
/// (v = 1 at the top pole). The same as Mitsuba's sphere turned so that its z axis is +y.
#[inline(always)]
fn sphere_uv(n: Vec3) -> glam::Vec2 {
    let phi = libm::atan2f(-n.z, n.x);
    let u = if phi < 0.0 {
        phi + std::f32::consts::TAU
    } else {
        phi
    } / std::f32::consts::TAU;
    let theta = libm::acosf(n.y.clamp(-1.0, 1.0));
    glam::Vec2::new(u, 1.0 - theta / std::f32::consts::PI)
}

/// [`Material::textured`] at `uv`, the shading normal `normal` perturbed by the material's
/// bump map if it has one (`tangents` are ∂p/∂u and ∂p/∂v there, as far as the material reads
/// them: see [`Integrator::parameterization`]), and for anisotropic materials the unit u
/// tangent perpendicular to that normal. Run out of line through
/// [`Kernels::apart`], so that the code of scenes without textures stays small (texture lookups
/// cost far more than the call) while the lookups are still compiled for the level.
struct TexturedAt<'a> {
    material: &'a Material,
    textures: &'a [crate::shade::Texture],
    uv: glam::Vec2,
    normal: Vec3,
    tangents: [Vec3; 2],
}

impl SimdWork for TexturedAt<'_> {
    type Output = (Material, Vec3, Option<Vec3>);
    #[inline(always)]
    fn run<K: Kernels>(self, _: K) -> Self::Output {
        textured_at(self)
    }
}

/// See [`TexturedAt`].
#[inline(always)]
fn textured_at(
    TexturedAt {
        material,
        textures,
        uv,
        normal,
        tangents,
    }: TexturedAt,
) -> (Material, Vec3, Option<Vec3>) {
    let normal = match material.maps.bump {
        Some((texture, scale)) => {
            let gradient = scale * textures[texture as usize].gradient(uv);
            crate::shade::bumped_normal(normal, tangents[0], tangents[1], gradient)
        }
        None => normal,
    };
    let tangent = match material.maps.exponent_v {
        Some(_) => in_tangent_plane(tangents[0], normal).try_normalize(),
        None => None,
    };
    (material.textured(textures, uv), normal, tangent)
}

/// The part of `tangent` perpendicular to the unit `normal` (not normalized): an anisotropic
/// lobe's u direction on the shading surface, found one way for a hit alone and in lanes.
#[inline(always)]
fn in_tangent_plane(tangent: Vec3, normal: Vec3) -> Vec3 {
    tangent - normal * normal.dot(tangent)
}

/// ∂p/∂u and ∂p/∂v of the triangle with `vertices` and texture coordinates `uvs`; zero when its
/// texture coordinates are degenerate.
#[inline(always)]
fn triangle_tangents(vertices: [Vec3; 3], uvs: [glam::Vec2; 3]) -> [Vec3; 2] {
    let (e1, e2) = (vertices[1] - vertices[0], vertices[2] - vertices[0]);
    let (d1, d2) = (uvs[1] - uvs[0], uvs[2] - uvs[0]);
    let det = d1.x * d2.y - d2.x * d1.y;
    if det == 0.0 || !det.is_finite() {
        return [Vec3::ZERO; 2];
    }
    [(d2.y * e1 - d1.y * e2) / det, (d1.x * e2 - d2.x * e1) / det]
}

/// The tangents ∂p/∂u, ∂p/∂v of a sphere of `radius` at outward unit normal `n`, for the
/// parameterization of [`sphere_uv`]: with n = (cos φ sin θ, cos θ, −sin φ sin θ), u = φ/2π and
/// v = 1 − θ/π, ∂p/∂φ = r·(n_z, 0, −n_x) and ∂p/∂θ = r·(n_x n_y / sin θ, −sin θ, n_z n_y / sin θ),
/// sin θ = |(n_x, n_z)|. Zero at the poles, where the parameterization has no tangents; ∂p/∂v
/// is left zero unless `along_v` is set (an anisotropic lobe reads only ∂p/∂u).
#[inline(always)]
fn sphere_tangents(n: Vec3, radius: f32, along_v: bool) -> [Vec3; 2] {
    // `Vec2::length`'s square, which is zero exactly where the length is.
    let sin_theta_squared = n.x * n.x + n.z * n.z;
    if sin_theta_squared == 0.0 {
        return [Vec3::ZERO; 2];
    }
    let dp_dphi = radius * Vec3::new(n.z, 0.0, -n.x);
    let dp_dv = if along_v {
        let sin_theta = sin_theta_squared.sqrt();
        let dp_dtheta =
            radius * Vec3::new(n.x * n.y / sin_theta, -sin_theta, n.z * n.y / sin_theta);
        -std::f32::consts::PI * dp_dtheta
    } else {
        Vec3::ZERO
    };
    [std::f32::consts::TAU * dp_dphi, dp_dv]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PreparedScene;
    use crate::geometry::PACKET;
    use crate::simd::Simd;

    /// The sphere's texture coordinates invert its parameterization p(u, v) = r·(cos φ sin θ,
    /// cos θ, −sin φ sin θ), φ = 2πu, θ = π(1 − v), and its tangents are that map's central
    /// differences (in f64, against the f32 closed forms).
    #[test]
    fn sphere_coordinates_and_tangents_match_the_parameterization() {
        let radius = 1.7_f64;
        let p = |u: f64, v: f64| {
            let (phi, theta) = (std::f64::consts::TAU * u, std::f64::consts::PI * (1.0 - v));
            [
                radius * phi.cos() * theta.sin(),
                radius * theta.cos(),
                -radius * phi.sin() * theta.sin(),
            ]
        };
        for (u, v) in [(0.1, 0.3), (0.45, 0.8), (0.7, 0.55), (0.93, 0.12)] {
            let [x, y, z] = p(u, v);
            let n = Vec3::new(x as f32, y as f32, z as f32) / radius as f32;
            let uv = sphere_uv(n);
            assert!(
                (uv.x as f64 - u).abs() < 1e-5 && (uv.y as f64 - v).abs() < 1e-5,
                "{uv}"
            );
            let tangents = sphere_tangents(n, radius as f32, true);
            let h = 1e-6;
            let (u_plus, u_minus) = (p(u + h, v), p(u - h, v));
            let (v_plus, v_minus) = (p(u, v + h), p(u, v - h));
            for k in 0..3 {
                let dp_du = (u_plus[k] - u_minus[k]) / (2.0 * h);
                let dp_dv = (v_plus[k] - v_minus[k]) / (2.0 * h);
                assert!((tangents[0][k] as f64 - dp_du).abs() < 1e-4, "{k}");
                assert!((tangents[1][k] as f64 - dp_dv).abs() < 1e-4, "{k}");
            }
        }
        let n = Vec3::new(0.6, 0.0, -0.8);
        let u_only = sphere_tangents(n, 2.0, false);
        assert_eq!(u_only, [sphere_tangents(n, 2.0, true)[0], Vec3::ZERO]);
        assert_eq!(sphere_tangents(Vec3::Y, 2.0, true), [Vec3::ZERO; 2]);
    }

    /// The blocks of a 64 × 48 view of `scene`, every ray shaded alone ([`Integrator::color_of`])
    /// and each block's shaded together ([`Integrator::block_colors`]), at every instruction set
    /// level: the same colors, objects and ray counts. Returns the shadow rays traced.
    fn compare_blocks(prepared: &PreparedScene) -> u64 {
        let mut shadow_rays = 0;
        for simd in Simd::supported() {
            let prepared = prepared.clone().with_simd(simd);
            let (scene, geometry) = (prepared.scene(), prepared.geometry());
            let camera = Camera::perspective(&scene.camera, 64, 48);
            let options = RenderOptions::default();
            let integrator = Integrator::new(scene, geometry, camera, &options);
            let mut shading = BlockShading::default();
            let mut lanes = PacketLanes::default();
            for (bx, by) in (0..6).flat_map(|by| (0..8).map(move |bx| (bx * 8, by * 8))) {
                let rays: Vec<Ray> = (0..PACKET as u32)
                    .map(|i| camera.ray((bx + i % 8) as f32 + 0.3, (by + i / 8) as f32 + 0.6))
                    .collect();
                let hits: Vec<Option<Hit>> = rays.iter().map(|r| geometry.closest_hit(r)).collect();
                let (mut alone, mut together) = (RayCounts::default(), RayCounts::default());
                let expected: Vec<(Vec3, u32)> = rays
                    .iter()
                    .zip(&hits)
                    .map(|(ray, hit)| integrator.color_of(ray, *hit, &mut alone))
                    .collect();
                let mut colors = vec![(Vec3::ZERO, 0); rays.len()];
                integrator.block_colors(
                    &rays,
                    &hits,
                    &mut colors,
                    &mut together,
                    &mut shading,
                    &mut lanes,
                );
                for (got, want) in colors.iter().zip(&expected) {
                    assert_eq!(
                        got.0.to_array().map(f32::to_bits),
                        want.0.to_array().map(f32::to_bits)
                    );
                    assert_eq!(got.1, want.1);
                }
                assert_eq!(together, alone);
                shadow_rays += alone.shadow;
            }
        }
        shadow_rays
    }

    #[test]
    fn a_block_shaded_together_gets_the_colors_of_its_rays_shaded_alone() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let mut deferred = 0;
        for name in [
            "meshes",
            "shading_modes",
            "spot_shadow",
            "textured",
            "bumped",
            "anisotropic",
            "big_mesh",
            "lights",
            "falloff",
            "spheres",
            "default",
        ] {
            let prepared = PreparedScene::load(&root.join(format!("{name}.ron"))).unwrap();
            let shadow_rays = compare_blocks(&prepared);
            if prepared.scene().shadows {
                assert!(shadow_rays > 1000, "{name}: {shadow_rays} shadow rays");
            }
            deferred += prepared.geometry().shadow_packets_pay() as u32;
        }
        // The terms are kept and traced in packets where the triangles' BVH has more than its
        // root (big_mesh and meshes among them) or there are only a few spheres (spheres,
        // default); elsewhere each ray is shaded alone.
        assert!(deferred >= 5, "{deferred}");
    }

    /// The same for anisotropic lobes on meshes (their u direction from texture coordinates)
    /// and spheres, with and without a texture, under a point and a directional light: the
    /// lanes' tangents made unit together give each hit what shading it alone gives.
    #[test]
    fn anisotropic_meshes_shaded_together_get_the_colors_of_their_rays_shaded_alone() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let dir = std::env::temp_dir().join(format!("phongrt-anisotropic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let at = |file: &str| root.join(file).display().to_string();
        let scene = format!(
            r#"Scene(
                camera: (position: (0.0, 2.4, 5.5), look_at: (0.0, 0.5, 0.0), fov: 45.0),
                film: (width: 64, height: 48, samples: 1),
                materials: {{
                    "a": (kd: (0.3, 0.3, 0.6), ks: (0.6, 0.6, 0.6), exponent: 8.0, exponent_v: 300.0),
                    "b": (kd: (0.6, 0.3, 0.2), ks: (0.5, 0.5, 0.5), exponent: 500.0, exponent_v: 7.5),
                    "c": (kd: Texture(path: "{checker}"), ks: (0.5, 0.5, 0.5), exponent: 20.0, exponent_v: 200.0),
                }},
                objects: [
                    Mesh(path: "{floor}", material: "a"),
                    Mesh(path: "{crate_mesh}", material: "b",
                         transform: [Rotate(axis: (0.0, 1.0, 0.0), degrees: 30.0), Translate((-1.0, 0.5, 0.0))]),
                    Sphere(center: (1.0, 0.7, 0.3), radius: 0.7, material: "c"),
                    Sphere(center: (0.0, 1.9, -0.5), radius: 0.4, material: "a"),
                ],
                lights: [
                    Point(position: (3.0, 6.0, 4.0), color: (40.0, 40.0, 38.0), falloff: InverseSquare),
                    Directional(direction: (-0.3, -1.0, -0.2), color: (0.5, 0.5, 0.5)),
                ],
            )"#,
            checker = at("textures/checker.png"),
            floor = at("meshes/textured_floor.obj"),
            crate_mesh = at("meshes/crate.obj"),
        );
        let path = dir.join("anisotropic_meshes.ron");
        std::fs::write(&path, scene).unwrap();
        let prepared = PreparedScene::load(&path).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(compare_blocks(&prepared) > 1000);
    }
}
