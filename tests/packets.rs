//! Packets of camera rays find the single-ray traversal's hits on every scene: each 8 × 8 block
//! of every scene in scenes/ and scenes/hard/ (the film's own camera, pixel centers and four
//! jittered samples per pixel), traced as a packet at every supported instruction set level,
//! against `closest_hit` ray by ray: the same hits, bit for bit, and where two triangles are
//! met at exactly the same distance, the one with the lower BVH position.

mod common;

use phongrt::PreparedScene;
use phongrt::geometry::{Hit, HitKind, PACKET, Ray};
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

#[test]
fn packets_find_the_single_ray_hits_of_every_scene() {
    let mut files = common::files_with_extension("scenes", "ron");
    files.extend(common::files_with_extension("scenes/hard", "ron"));
    let (mut rays_checked, mut ties) = (0usize, 0usize);
    for file in &files {
        let prepared = PreparedScene::load(file).unwrap_or_else(|e| panic!("{e}"));
        let film = prepared.scene().film;
        // At most 96 × 64 pixels of the film's view, so that the big meshes stay quick.
        let (width, height) = (film.width.min(96), film.height.min(64));
        let camera = Camera::perspective(&prepared.scene().camera, width, height);
        let small = prepared.geometry().counts().1 <= 2000;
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
    }
    assert!(files.len() >= 15, "{files:?}");
    eprintln!("{rays_checked} rays, {ties} hit two triangles at the same distance");
    assert!(rays_checked > 100_000);
    // The rule for equal distances is exercised: rays through shared edges of closed meshes.
    assert!(ties > 50, "{ties} ties");
}
