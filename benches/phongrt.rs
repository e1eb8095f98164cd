//! Criterion benchmarks (`cargo bench`): a whole frame of every scene in scenes/, closest-hit
//! (ray by ray and in packets of 8 × 8 blocks) and any-hit traversal (ray by ray and in
//! packets of a block's shadow rays) alone on the 102 400-triangle torus, and the Phong shader
//! alone. Nothing here runs under `cargo test`.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use phongrt::PreparedScene;
use phongrt::geometry::{Geometry, PACKET, Ray};
use phongrt::render::{Camera, RenderOptions};
use phongrt::scene::Scene;
use phongrt::shade::{Falloff, Light, Material, SpotCone, shade};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn frames(c: &mut Criterion) {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    let mut group = c.benchmark_group("frame");
    group.sample_size(10);
    for file in files {
        let scene = PreparedScene::load(&file).unwrap();
        let name = file.file_stem().unwrap().to_string_lossy().into_owned();
        group.bench_function(&name, |b| {
            b.iter(|| black_box(scene.render(&RenderOptions::default()).unwrap()))
        });
    }
    group.finish();
}

/// The 102 400-triangle torus of `big_mesh` alone (without its sphere) and a camera ray
/// through every pixel center of a 320 × 240 film, 8 × 8 block after block (each block's 64
/// rays in a row).
fn big_mesh() -> (Geometry, Vec<Ray>) {
    let scene = Scene::load(&root().join("scenes/big_mesh.ron")).unwrap();
    let geometry = Geometry::build(&[], &scene.meshes);
    let rays = block_rays(
        &Camera::perspective(&scene.camera, 320, 240),
        (0, 0),
        (40, 30),
    );
    (geometry, rays)
}

/// Camera rays through the pixel centers of `blocks` (columns, rows) 8 × 8 blocks from block
/// `first`, block after block.
fn block_rays(camera: &Camera, first: (u32, u32), blocks: (u32, u32)) -> Vec<Ray> {
    (0..blocks.0 * blocks.1)
        .flat_map(|b| {
            let (bx, by) = (first.0 + b % blocks.0, first.1 + b / blocks.0);
            (0..64).map(move |i| (bx * 8 + i % 8, by * 8 + i / 8))
        })
        .map(|(x, y)| camera.ray(x as f32 + 0.5, y as f32 + 0.5))
        .collect()
}

/// Shadow rays from the hits of each block of `rays` (64 camera rays in a row) towards
/// `light`, block by block.
fn shadow_blocks(geometry: &Geometry, rays: &[Ray], light: Vec3) -> Vec<Vec<Ray>> {
    rays.chunks(PACKET)
        .map(|block| {
            block
                .iter()
                .filter_map(|r| geometry.closest_hit(r).map(|h| r.at(h.t * 0.9999)))
                .map(|p| Ray::new(p, (light - p).normalize(), (light - p).length()))
                .collect()
        })
        .collect()
}

fn traversal(c: &mut Criterion) {
    let (geometry, rays) = big_mesh();
    let mut group = c.benchmark_group("traversal_102k_triangles");
    group.sample_size(20);
    // The same 76 800 rays as dense as in a 1920 × 1080 frame: the 320 × 240 pixels at its
    // center.
    let scene = Scene::load(&root().join("scenes/big_mesh.ron")).unwrap();
    let dense = block_rays(
        &Camera::perspective(&scene.camera, 1920, 1080),
        (100, 52),
        (40, 30),
    );
    // Shadow rays: from each camera hit towards a light above.
    let light = Vec3::new(2.5, 4.0, -3.5);
    for (suffix, rays) in [("", &rays), ("_1080p_density", &dense)] {
        group.throughput(criterion::Throughput::Elements(rays.len() as u64));
        group.bench_function(format!("closest_hit_camera_rays{suffix}"), |b| {
            b.iter(|| {
                rays.iter()
                    .filter(|r| geometry.closest_hit(r).is_some())
                    .count()
            })
        });
        group.bench_function(format!("closest_hit_camera_ray_packets{suffix}"), |b| {
            let mut hits = vec![None; PACKET];
            b.iter(|| {
                let mut found = 0;
                for block in rays.chunks(PACKET) {
                    geometry.packet_hits(block, &mut hits[..block.len()]);
                    found += hits.iter().filter(|h| h.is_some()).count();
                }
                found
            })
        });
        let shadow = shadow_blocks(&geometry, rays, light);
        let count: usize = shadow.iter().map(Vec::len).sum();
        group.throughput(criterion::Throughput::Elements(count as u64));
        group.bench_function(format!("any_hit_shadow_rays{suffix}"), |b| {
            b.iter(|| {
                shadow
                    .iter()
                    .flatten()
                    .filter(|r| geometry.occluded(r))
                    .count()
            })
        });
        group.bench_function(format!("any_hit_shadow_ray_packets{suffix}"), |b| {
            let mut answers = [false; PACKET];
            b.iter(|| {
                let mut occluded = 0;
                for block in &shadow {
                    geometry.packet_occluded(block, &mut answers[..block.len()]);
                    occluded += answers[..block.len()].iter().filter(|&&o| o).count();
                }
                occluded
            })
        });
    }
    group.finish();
}

fn shader(c: &mut Criterion) {
    let material = Material::new(
        Vec3::splat(0.1),
        Vec3::new(0.6, 0.4, 0.2),
        Vec3::splat(0.4),
        40.0,
    );
    let diffuse = Material::new(Vec3::ZERO, Vec3::new(0.6, 0.4, 0.2), Vec3::ZERO, 1.0);
    let lights = [
        Light::Point {
            position: Vec3::new(3.0, 5.0, 4.0),
            color: Vec3::splat(30.0),
            falloff: Falloff::InverseSquare,
        },
        Light::Spot {
            position: Vec3::new(0.0, 5.0, 0.0),
            direction: -Vec3::Y,
            color: Vec3::splat(20.0),
            cone: SpotCone::new(0.5, 0.3),
            falloff: Falloff::InverseSquare,
        },
        Light::Directional {
            direction: Vec3::new(-0.3, -1.0, -0.2).normalize(),
            color: Vec3::splat(0.2),
        },
    ];
    let points: Vec<(Vec3, Vec3)> = (0..4096)
        .map(|i| {
            let a = i as f32 * 0.01;
            let n = Vec3::new(a.sin(), 1.0, a.cos()).normalize();
            (Vec3::new(a.cos(), 0.0, a.sin()), n)
        })
        .collect();
    let mut group = c.benchmark_group("shader");
    group.throughput(criterion::Throughput::Elements(points.len() as u64));
    for (name, m) in [("phong_3_lights", material), ("diffuse_3_lights", diffuse)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                points
                    .iter()
                    .map(|&(p, n)| {
                        shade(p, n, Vec3::Y, &m, Vec3::splat(0.1), &lights, |_, _, _| 1.0)
                    })
                    .sum::<Vec3>()
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    // No HTML plots: phongrt's plotters draws text with ab_glyph, which criterion's plots lack a font for.
    config = Criterion::default().without_plots();
    targets = frames, traversal, shader
}
criterion_main!(benches);
