//! Bump mapping (notes §1.4: perturbing the shading normal) against the analytic normal of the
//! height field the map holds: a plane whose height map is a sinusoid shades, at every pixel,
//! as the surface y = s·h(u) would by its true normal; a sphere bumped by a sinusoid around its
//! axis shades as the displaced sphere (R + s·h)·n would; a flat height map changes nothing.

mod common;

use std::path::PathBuf;

use glam::DVec3;

/// Texels across the height map and its periods.
const WIDTH: u32 = 1024;
const PERIODS: f64 = 2.0;
/// Height of a texel value of 1, in scene units.
const SCALE: f64 = 0.05;

/// The height map's value at u (the same in every row).
fn height(u: f64) -> f64 {
    0.5 + 0.5 * (std::f64::consts::TAU * PERIODS * u).sin()
}

/// A 16-bit gray height map of the sinusoid (texel centers at (i + ½)/WIDTH), a flat one, and
/// the quad on y = 0 with u = (x + 1)/2, v = (1 − z)/2.
fn assets(name: &str) -> PathBuf {
    let dir = common::dir_with_uv_quad(&format!("bump-{name}"));
    let wave = image::ImageBuffer::from_fn(WIDTH, 4, |i, _| {
        let u = (i as f64 + 0.5) / WIDTH as f64;
        image::Luma([(height(u) * 65535.0).round() as u16])
    });
    wave.save(dir.join("wave.png")).unwrap();
    let flat = image::ImageBuffer::from_fn(8, 8, |_, _| image::Luma([30000u16]));
    flat.save(dir.join("flat.png")).unwrap();
    dir
}

#[test]
fn a_bump_mapped_plane_shades_by_the_analytic_normal_of_its_height_field() {
    let dir = assets("plane");
    let scene = common::scene_in(
        &dir,
        &format!(
            r#"Scene(
                camera: (position: (0.0, 2.0, 0.0), look_at: (0.0, 0.0, 0.0), up: (0.0, 0.0, -1.0), fov: 60.0),
                film: (width: 80, height: 60, samples: 1),
                materials: {{ "b": (kd: (1.0, 1.0, 1.0), bump: Bump(path: "wave.png", scale: {SCALE})) }},
                objects: [ Mesh(path: "quad.obj", material: "b") ],
                lights: [ Directional(direction: (-0.6, -1.0, 0.2), color: (1.0, 1.0, 1.0)) ],
            )"#
        ),
    );
    let image = common::render_scene(&scene);
    let camera = common::TestCamera::new(
        DVec3::new(0.0, 2.0, 0.0),
        DVec3::ZERO,
        DVec3::new(0.0, 0.0, -1.0),
        60.0,
        80,
        60,
    );
    let to_light = DVec3::new(0.6, 1.0, -0.2).normalize();
    let (mut checked, mut varied) = (0, 0.0f64);
    for y in 0..60 {
        for x in 0..80 {
            let d = camera.direction(x, y);
            let hit = camera.eye + d * (-camera.eye.y / d.y);
            if hit.x.abs() > 0.98 || hit.z.abs() > 0.98 {
                continue;
            }
            // y = s·h(u(x)), u = (x + 1)/2: the normal is (−∂y/∂x, 1, 0), normalized.
            let u = (hit.x + 1.0) / 2.0;
            let dh_du =
                0.5 * std::f64::consts::TAU * PERIODS * (std::f64::consts::TAU * PERIODS * u).cos();
            let slope = SCALE * dh_du / 2.0;
            let normal = DVec3::new(-slope, 1.0, 0.0).normalize();
            let expected = DVec3::splat(normal.dot(to_light).max(0.0));
            let got = image.get(x, y);
            let error = common::diff(got, expected);
            assert!(error < 3e-3, "({x}, {y}) u {u:.4}: {got} vs {expected}");
            varied = varied.max((expected.x - to_light.y).abs());
            checked += 1;
        }
    }
    assert!(checked > 2500, "{checked}");
    // The bumps do change the shading: up to this much from the flat plane's.
    assert!(varied > 0.05, "{varied}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_flat_height_map_leaves_a_sphere_as_it_was() {
    let dir = assets("sphere");
    let scene = |bump: &str| {
        common::scene_in(
            &dir,
            &format!(
                r#"Scene(
                    camera: (position: (0.0, 0.0, 5.0), look_at: (0.0, 0.0, 0.0), fov: 30.0),
                    film: (width: 48, height: 48, samples: 1),
                    materials: {{ "s": (kd: (0.7, 0.5, 0.3), ks: (0.3, 0.3, 0.3), exponent: 20.0{bump}) }},
                    objects: [ Sphere(center: (0.0, 0.0, 0.0), radius: 1.0, material: "s") ],
                    lights: [ Point(position: (3.0, 4.0, 5.0), color: (30.0, 30.0, 30.0), falloff: InverseSquare) ],
                )"#
            ),
        )
    };
    let plain = common::render_scene(&scene(""));
    let flat = common::render_scene(&scene(r#", bump: Bump(path: "flat.png", scale: 0.3)"#));
    let wavy = common::render_scene(&scene(r#", bump: Bump(path: "wave.png", scale: 0.3)"#));
    assert_eq!(plain.pixels, flat.pixels);
    let changed = plain
        .pixels
        .iter()
        .zip(&wavy.pixels)
        .filter(|(a, b)| (**a - **b).abs().max_element() > 0.01)
        .count();
    assert!(
        changed > 300,
        "{changed} pixels changed by a wavy height map"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bump_mapped_sphere_shades_by_the_analytic_normal_of_its_displaced_surface() {
    // Height h(u) = ½ + ½ sin(2π·PERIODS·u) around the sphere (u = φ/2π); the displaced surface
    // is (R + s·h(φ))·n(φ, θ). Blinn's formula leaves out terms of order s·h/R.
    let dir = assets("sphere-analytic");
    let s = 0.05;
    let scene = common::scene_in(
        &dir,
        &format!(
            r#"Scene(
                camera: (position: (0.0, 0.0, 5.0), look_at: (0.0, 0.0, 0.0), fov: 30.0),
                film: (width: 64, height: 64, samples: 1),
                materials: {{ "b": (kd: (1.0, 1.0, 1.0), bump: Bump(path: "wave.png", scale: {s})) }},
                objects: [ Sphere(center: (0.0, 0.0, 0.0), radius: 1.0, material: "b") ],
                lights: [ Directional(direction: (-0.5, -0.3, -1.0), color: (1.0, 1.0, 1.0)) ],
            )"#
        ),
    );
    let image = common::render_scene(&scene);
    let camera = common::TestCamera::new(
        DVec3::new(0.0, 0.0, 5.0),
        DVec3::ZERO,
        DVec3::Y,
        30.0,
        64,
        64,
    );
    let to_light = DVec3::new(0.5, 0.3, 1.0).normalize();
    let tau = std::f64::consts::TAU;
    let (mut checked, mut varied) = (0, 0.0f64);
    for y in 0..64 {
        for x in 0..64 {
            let Some((n, _)) = common::unit_sphere_hit(camera.eye, camera.direction(x, y)) else {
                continue;
            };
            // Away from the silhouette and the poles.
            if n.z < 0.3 || n.y.abs() > 0.8 {
                continue;
            }
            let phi = (-n.z).atan2(n.x).rem_euclid(tau);
            let theta = n.y.acos();
            let u = phi / tau;
            // n(φ, θ) = (cos φ sin θ, cos θ, −sin φ sin θ) and its derivatives.
            let dn_dphi = DVec3::new(-phi.sin() * theta.sin(), 0.0, -phi.cos() * theta.sin());
            let dn_dtheta = DVec3::new(
                phi.cos() * theta.cos(),
                -theta.sin(),
                -phi.sin() * theta.cos(),
            );
            let h = height(u);
            let dh_dphi = 0.5 * tau * PERIODS * (tau * PERIODS * u).cos() / tau;
            let radius = 1.0 + s * h;
            let along_phi = s * dh_dphi * n + radius * dn_dphi;
            let along_theta = radius * dn_dtheta;
            let mut normal = along_phi.cross(along_theta).normalize();
            if normal.dot(n) < 0.0 {
                normal = -normal;
            }
            let expected = DVec3::splat(normal.dot(to_light).max(0.0));
            let got = image.get(x, y);
            let error = common::diff(got, expected);
            assert!(error < 5e-3, "({x}, {y}) u {u:.4}: {got} vs {expected}");
            varied = varied.max((expected.x - n.dot(to_light).max(0.0)).abs());
            checked += 1;
        }
    }
    assert!(checked > 800, "{checked}");
    assert!(
        varied > 0.02,
        "the bumps barely change the shading: {varied}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
