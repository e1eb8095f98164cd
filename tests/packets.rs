//! Packets of camera rays find the single-ray traversal's hits on every scene: each 8 × 8 block
//! of every scene in scenes/ and scenes/hard/ (the film's own camera, pixel centers and four
//! jittered samples per pixel), traced as a packet at every supported instruction set level,
//! against `closest_hit` ray by ray.

mod common;

use phongrt::PreparedScene;
use phongrt::geometry::{Hit, HitKind, PACKET, Ray};
use phongrt::render::Camera;
use phongrt::simd::Simd;

/// The distance at which `ray` meets the primitive of `hit`, tested on its own.
fn own_distance(scene: &PreparedScene, ray: &Ray, hit: &Hit) -> Option<f32> {
    let geometry = scene.geometry();
    match hit.kind {
        HitKind::Triangle { index, .. } => {
            let (triangle, _) = geometry.triangle(index);
            triangle.intersect(ray, &ray.shear()).map(|h| h.t)
        }
        HitKind::Sphere(index) => {
            let t = geometry.sphere(index).intersect(ray);
            t.is_finite().then_some(t)
        }
    }
}

#[test]
fn packets_find_the_single_ray_hits_of_every_scene() {
    let mut files = common::files_with_extension("scenes", "ron");
    files.extend(common::files_with_extension("scenes/hard", "ron"));
    let (mut rays_checked, mut other_primitive) = (0usize, 0usize);
    for file in &files {
        let prepared = PreparedScene::load(file).unwrap_or_else(|e| panic!("{e}"));
        let film = prepared.scene().film;
        // At most 96 × 64 pixels of the film's view, so that the big meshes stay quick.
        let (width, height) = (film.width.min(96), film.height.min(64));
        let camera = Camera::perspective(&prepared.scene().camera, width, height);
        for simd in Simd::supported() {
            let scene = prepared.clone().with_simd(simd);
            let geometry = scene.geometry();
            for (dx, dy) in [(0.5, 0.5), (0.1, 0.3), (0.9, 0.7), (0.25, 0.95), (0.0, 0.0)] {
                for by in (0..height).step_by(8) {
                    for bx in (0..width).step_by(8) {
                        let rays: Vec<Ray> = (by..(by + 8).min(height))
                            .flat_map(|y| (bx..(bx + 8).min(width)).map(move |x| (x, y)))
                            .map(|(x, y)| camera.ray(x as f32 + dx, y as f32 + dy))
                            .collect();
                        assert!(rays.len() <= PACKET);
                        let mut hits = vec![None; rays.len()];
                        geometry.packet_hits(&rays, &mut hits);
                        for (ray, hit) in rays.iter().zip(&hits) {
                            let single = geometry.closest_hit(ray);
                            let name = file.display();
                            assert_eq!(hit.map(|h| h.t), single.map(|h| h.t), "{name}: {ray:?}");
                            if let (Some(hit), Some(single)) = (hit, single)
                                && hit.kind != single.kind
                            {
                                // Another primitive only where it is met at exactly the
                                // same distance.
                                assert_eq!(own_distance(&scene, ray, hit), Some(single.t));
                                other_primitive += 1;
                            }
                            rays_checked += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(files.len() >= 15, "{files:?}");
    eprintln!("{rays_checked} rays, {other_primitive} tied with another primitive");
    assert!(rays_checked > 100_000);
}
