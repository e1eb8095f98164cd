//! Packets of camera rays find the single-ray traversal's hits on every scene: each 8 × 8 block
//! of every scene in scenes/ and scenes/hard/ (the film's own camera, pixel centers and four
//! jittered samples per pixel), traced as a packet at every supported instruction set level,
//! against `closest_hit` ray by ray: the same hits, bit for bit, and where two triangles are
//! met at exactly the same distance, the one with the lower BVH position. Packets of shadow
//! rays, from each block's hits towards each light, answer `occluded` ray by ray.

mod common;

use glam::Vec3;
use phongrt::PreparedScene;
use phongrt::geometry::{Geometry, Hit, HitKind, PACKET, Ray, offset_ray_origin};
use phongrt::render::Camera;
use phongrt::simd::Simd;

/// Whether `ray` meets another triangle at exactly the distance of its hit `hit`; then the
/// hit must be the one with the lower BVH position.
fn tied(scene: &PreparedScene, ray: &Ray, hit: &Hit) -> bool {
    let HitKind::Triangle { index, .. } = hit.kind else {
        return false;
    };
    let geometry = scene.geometry();
    let (_, triangles) = geometry.counts();
    let mut tied = false;
    for other in 0..triangles as u32 {
        let (triangle, _) = geometry.triangle(other);
        if other != index
            && triangle
                .intersect(ray, &ray.shear())
                .is_some_and(|h| h.t == hit.t)
        {
            assert!(index < other, "{ray:?}: {other} at the distance of {index}");
            tied = true;
        }
    }
    tied
}

/// Every scene in scenes/ and scenes/hard/, loaded, with a camera on at most 96 × 64 pixels
/// of its film's view (so that the big meshes stay quick) and that view's size.
fn scenes() -> Vec<(std::path::PathBuf, PreparedScene, Camera, (u32, u32))> {
    let mut files = common::files_with_extension("scenes", "ron");
    files.extend(common::files_with_extension("scenes/hard", "ron"));
    assert!(files.len() >= 15, "{files:?}");
    files
        .into_iter()
        .map(|file| {
            let prepared = PreparedScene::load(&file).unwrap_or_else(|e| panic!("{e}"));
            let film = prepared.scene().film;
            let size = (film.width.min(96), film.height.min(64));
            let camera = Camera::perspective(&prepared.scene().camera, size.0, size.1);
            (file, prepared, camera, size)
        })
        .collect()
}

/// The camera rays of each 8 × 8 block of a view of `size` (blocks cut short at its right and
/// bottom edges), through each pixel at offset `(dx, dy)`.
fn blocks(camera: &Camera, (width, height): (u32, u32), (dx, dy): (f32, f32)) -> Vec<Vec<Ray>> {
    let mut blocks = Vec::new();
    for by in (0..height).step_by(8) {
        for bx in (0..width).step_by(8) {
            let rays: Vec<Ray> = (by..(by + 8).min(height))
                .flat_map(|y| (bx..(bx + 8).min(width)).map(move |x| (x, y)))
                .map(|(x, y)| camera.ray(x as f32 + dx, y as f32 + dy))
                .collect();
            assert!(rays.len() <= PACKET);
            blocks.push(rays);
        }
    }
    blocks
}

#[test]
fn packets_find_the_single_ray_hits_of_every_scene() {
    let (mut rays_checked, mut ties) = (0usize, 0usize);
    for (file, prepared, camera, size) in scenes() {
        let small = prepared.geometry().counts().1 <= 2000;
        for simd in Simd::supported() {
            let scene = prepared.clone().with_simd(simd);
            let geometry = scene.geometry();
            for offset in [(0.5, 0.5), (0.1, 0.3), (0.9, 0.7), (0.25, 0.95), (0.0, 0.0)] {
                for rays in blocks(&camera, size, offset) {
                    let mut hits = vec![None; rays.len()];
                    geometry.packet_hits(&rays, &mut hits);
                    for (ray, hit) in rays.iter().zip(&hits) {
                        let single = geometry.closest_hit(ray);
                        assert_eq!(*hit, single, "{}: {ray:?}", file.display());
                        rays_checked += 1;
                        // The tie check tests every triangle: small meshes, one level.
                        if small && simd == Simd::PORTABLE {
                            ties += single.is_some_and(|h| tied(&scene, ray, &h)) as usize;
                        }
                    }
                }
            }
        }
    }
    eprintln!("{rays_checked} rays, {ties} hit two triangles at the same distance");
    assert!(rays_checked > 100_000);
    // The rule for equal distances is exercised: rays through shared edges of closed meshes.
    assert!(ties > 50, "{ties} ties");
}

/// The shadow ray from `hit` of `ray` towards `light`, as the renderer aims it: from the hit
/// point lifted off the surface on the light's side, ending just short of a point light.
fn shadow_ray(
    geometry: &Geometry,
    ray: &Ray,
    hit: &Hit,
    light: &phongrt::shade::Light,
) -> Option<Ray> {
    let (point, normal, magnitude) = match hit.kind {
        HitKind::Sphere(index) => {
            let (point, normal) = geometry.sphere(index).surface_point(ray.at(hit.t));
            (point, normal, 0.0)
        }
        HitKind::Triangle { index, b1, b2 } => {
            let (triangle, _) = geometry.triangle(index);
            let [a, b, c] = triangle.vertices;
            let magnitude = a.abs().max(b.abs()).max(c.abs()).max_element();
            (
                triangle.point(b1, b2),
                triangle.normal().normalize(),
                magnitude,
            )
        }
    };
    let (direction, distance) = light.direction_from(point)?;
    let side = if normal.dot(direction) >= 0.0 {
        normal
    } else {
        -normal
    };
    let tmax = if distance.is_finite() {
        distance * (1.0 - 1.0 / 65_536.0)
    } else {
        distance
    };
    Some(Ray::new(
        offset_ray_origin(point, side, magnitude),
        direction,
        tmax,
    ))
}

#[test]
fn shadow_packets_answer_the_single_ray_occlusion_of_every_scene() {
    let (mut occluded, mut lit) = (0usize, 0usize);
    for (file, prepared, camera, size) in scenes() {
        // Directional, point and spot lights of the scene, and a point light at the eye
        // (shadow rays back along the camera rays).
        let mut lights = prepared.scene().lights.clone();
        lights.push(phongrt::shade::Light::Point {
            position: prepared.scene().camera.position,
            color: Vec3::ONE,
            falloff: phongrt::shade::Falloff::None,
        });
        for simd in Simd::supported() {
            let scene = prepared.clone().with_simd(simd);
            let geometry = scene.geometry();
            for offset in [(0.5, 0.5), (0.0, 0.0)] {
                for rays in blocks(&camera, size, offset) {
                    let mut hits = vec![None; rays.len()];
                    geometry.packet_hits(&rays, &mut hits);
                    for light in &lights {
                        let shadow: Vec<Ray> = rays
                            .iter()
                            .zip(&hits)
                            .filter_map(|(ray, hit)| {
                                shadow_ray(geometry, ray, hit.as_ref()?, light)
                            })
                            .collect();
                        let mut answers = vec![false; shadow.len()];
                        geometry.packet_occluded(&shadow, &mut answers);
                        for (ray, &answer) in shadow.iter().zip(&answers) {
                            let single = geometry.occluded(ray);
                            assert_eq!(answer, single, "{}: {ray:?}", file.display());
                            *if answer { &mut occluded } else { &mut lit } += 1;
                        }
                    }
                }
            }
        }
    }
    eprintln!("{occluded} shadow rays occluded, {lit} lit");
    assert!(
        occluded > 20_000 && lit > 20_000,
        "{occluded} occluded, {lit} lit"
    );
}
