//! Numerical stability on hard cases, each with a measured bound: translation and scale
//! invariance, no shadow acne on convex objects, the shadow terminator, watertightness from
//! inside closed meshes, extreme spheres, lights on surfaces, degenerate input and contact
//! shadows. The scenes are in scenes/hard/. Figures are printed (run with `--nocapture`).

mod common;

use std::path::{Path, PathBuf};

use common::{TestCamera, render_scene, render_scene_with, root};
use glam::{DVec3, Vec3};
use phongrt::geometry::{Geometry, HitKind};
use phongrt::image::compare::compare;
use phongrt::image::{Image, linear_to_srgb};
use phongrt::render::{Camera, RenderOptions};
use phongrt::scene::Scene;
use phongrt::scene::description::{
    FalloffDescription, LightDescription, ObjectDescription, SceneDescription, TransformDescription,
};

fn hard() -> PathBuf {
    root().join("scenes/hard")
}

fn description(name: &str) -> SceneDescription {
    let path = hard().join(format!("{name}.ron"));
    let text = std::fs::read_to_string(&path).unwrap();
    phongrt::scene::parse_description(&text, &path).unwrap()
}

fn scene(d: SceneDescription) -> Scene {
    Scene::from_description(d, Path::new("hard.ron"), &hard()).unwrap_or_else(|e| panic!("{e}"))
}

/// The whole scene scaled by `s` about the origin, then moved by `offset`; inverse-square
/// lights are made s² brighter so the image stays the same.
fn moved(mut d: SceneDescription, s: f64, offset: DVec3) -> SceneDescription {
    let p = |t: (f64, f64, f64)| {
        let v = DVec3::new(t.0, t.1, t.2) * s + offset;
        (v.x, v.y, v.z)
    };
    d.camera.position = p(d.camera.position);
    d.camera.look_at = p(d.camera.look_at);
    for o in &mut d.objects {
        match o {
            ObjectDescription::Sphere { center, radius, .. } => {
                *center = p(*center);
                *radius *= s;
            }
            ObjectDescription::Mesh { transform, .. } => {
                transform.push(TransformDescription::Scale((s, s, s)));
                transform.push(TransformDescription::Translate((
                    offset.x, offset.y, offset.z,
                )));
            }
        }
    }
    let brighter = |c: &mut (f64, f64, f64), f: &Option<FalloffDescription>| {
        if matches!(f, Some(FalloffDescription::InverseSquare)) {
            *c = (c.0 * s * s, c.1 * s * s, c.2 * s * s);
        }
    };
    for l in &mut d.lights {
        match l {
            LightDescription::Point {
                position,
                color,
                falloff,
            } => {
                *position = p(*position);
                brighter(color, falloff);
            }
            LightDescription::Spot {
                position,
                color,
                falloff,
                ..
            } => {
                *position = p(*position);
                brighter(color, falloff);
            }
            LightDescription::Directional { .. } => {}
        }
    }
    d
}

fn bits(image: &Image) -> Vec<u32> {
    image
        .pixels
        .iter()
        .flat_map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

fn without_shadows(mut d: SceneDescription) -> SceneDescription {
    d.shadows = false;
    d
}

#[test]
fn translation_invariance_at_1e4_and_1e5() {
    let base = render_scene(&scene(description("invariance")));
    for offset in [
        DVec3::new(1e4, -0.7e4, 1.3e4),
        DVec3::new(1e5, 0.6e5, -1.1e5),
    ] {
        let far = render_scene(&scene(moved(description("invariance"), 1.0, offset)));
        let m = compare(&far, &base).unwrap();
        eprintln!(
            "moved by {offset}: relMSE {:.2e}, bad {:.4}%",
            m.rel_mse,
            m.bad_pixel_share * 100.0
        );
        assert!(
            m.rel_mse <= 1e-4 && m.bad_pixel_share <= 1e-3,
            "{offset}: {m:?}"
        );
    }
}

#[test]
fn scale_invariance_at_1e_minus_3_and_1e3() {
    let base = render_scene(&scene(description("invariance")));
    for s in [1e-3, 1e3] {
        let scaled = render_scene(&scene(moved(description("invariance"), s, DVec3::ZERO)));
        let m = compare(&scaled, &base).unwrap();
        eprintln!(
            "scaled by {s}: relMSE {:.2e}, bad {:.4}%",
            m.rel_mse,
            m.bad_pixel_share * 100.0
        );
        assert!(m.rel_mse <= 1e-4 && m.bad_pixel_share <= 1e-3, "{s}: {m:?}");
    }
}

#[test]
fn convex_objects_never_shadow_themselves_at_any_scale_offset_or_light_angle() {
    let lights = [
        "Point(position: (1.0, 6.0, 3.0), color: (40.0, 40.0, 40.0), falloff: InverseSquare)",
        // Grazing: almost parallel to the cube's faces and tangent to much of the spheres.
        "Directional(direction: (1.0, -0.001, 0.0), color: (1.0, 1.0, 1.0))",
        "Directional(direction: (0.0, -1.0, 0.0001), color: (1.0, 1.0, 1.0))",
        "Point(position: (-2.4, 1.0000001, 0.0), color: (1.0, 1.0, 1.0), falloff: InverseSquare)",
    ];
    let path = hard().join("convex.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut checked = 0;
    for light in lights {
        let with_light = text.replace(
            "lights: [ Point(position: (1.0, 6.0, 3.0), color: (40.0, 40.0, 40.0), falloff: InverseSquare) ]",
            &format!("lights: [ {light} ]"),
        );
        let all = phongrt::scene::parse_description(&with_light, &path).unwrap();
        // One object at a time, so that only self-shadowing could differ.
        for object in 0..all.objects.len() {
            let mut d = all.clone();
            d.objects = vec![all.objects[object].clone()];
            for (s, offset) in [
                (1.0, DVec3::ZERO),
                (1e-3, DVec3::ZERO),
                (1e3, DVec3::ZERO),
                (1.0, DVec3::new(1e4, 1e4, -1e4)),
                (1.0, DVec3::new(-1e5, 1e5, 1e5)),
            ] {
                let on = render_scene(&scene(moved(d.clone(), s, offset)));
                let off = render_scene(&scene(without_shadows(moved(d.clone(), s, offset))));
                let differing = on
                    .pixels
                    .iter()
                    .zip(&off.pixels)
                    .filter(|(a, b)| a != b)
                    .count();
                assert_eq!(
                    differing, 0,
                    "objects[{object}] under {light} at scale {s}, offset {offset}: {differing} pixels differ"
                );
                assert_eq!(bits(&on), bits(&off));
                checked += 1;
            }
        }
    }
    eprintln!("{checked} convex renders: shadows on = shadows off, bit for bit");
}

/// Pixels (1 sample, the center) where the shadowed image is darker than the unshadowed one by
/// more than 0.1 in sRGB, away from silhouettes: the jagged steps of the shadow terminator.
fn terminator_steps(fix: bool) -> usize {
    let mut d = description("terminator");
    d.film.samples = Some(1);
    let sc = scene(d.clone());
    let options = RenderOptions {
        terminator_fix: fix,
        ..Default::default()
    };
    let on = render_scene_with(&sc, &options);
    let off = render_scene(&scene(without_shadows(d)));
    let geometry = Geometry::build(&sc.spheres, &sc.meshes);
    let camera = Camera::perspective(&sc.camera, sc.film.width, sc.film.height);
    let (w, h) = (sc.film.width, sc.film.height);
    let hit = |x: i64, y: i64| {
        x < 0 || y < 0 || x >= w as i64 || y >= h as i64 || {
            geometry
                .closest_hit(&camera.ray(x as f32 + 0.5, y as f32 + 0.5))
                .is_some()
        }
    };
    let mut steps = 0;
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let interior = (-2..=2).all(|dy| (-2..=2).all(|dx| hit(x + dx, y + dy)));
            if !interior {
                continue;
            }
            let i = (y as u32 * w + x as u32) as usize;
            let (a, b) = (on.pixels[i], off.pixels[i]);
            if (linear_to_srgb(b.x) - linear_to_srgb(a.x)) > 0.1 {
                steps += 1;
            }
        }
    }
    steps
}

#[test]
fn shadow_terminator_has_no_jagged_steps_on_coarse_smooth_meshes() {
    let before = terminator_steps(false);
    let after = terminator_steps(true);
    eprintln!("terminator step pixels: {before} without Hanika's offset, {after} with it");
    assert!(
        before > 100,
        "the test must see the artifact when the fix is off ({before})"
    );
    assert!(
        after <= before / 50,
        "{after} step pixels remain (before: {before})"
    );
}

/// Camera rays from `eye` through every pixel and sample of a `size`² film looking at `target`
/// that hit nothing.
fn leaked_rays(geometry: &Geometry, eye: Vec3, target: Vec3, size: u32, samples: u32) -> usize {
    let spec = phongrt::scene::CameraSpec {
        position: eye,
        forward: (target - eye).normalize(),
        up: if (target - eye).normalize().y.abs() > 0.99 {
            Vec3::Z
        } else {
            Vec3::Y
        },
        fov_degrees: 120.0,
    };
    let camera = Camera::perspective(&spec, size, size);
    let mut leaks = 0;
    for y in 0..size {
        for x in 0..size {
            for s in 0..samples {
                let (u, v) = phongrt::render::sampler::sample_offset(x, y, s, samples);
                if geometry
                    .closest_hit(&camera.ray(x as f32 + u, y as f32 + v))
                    .is_none()
                {
                    leaks += 1;
                }
            }
        }
    }
    leaks
}

#[test]
fn closed_meshes_are_watertight_from_inside() {
    let dir = std::env::temp_dir().join(format!("phongrt-watertight-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let big = dir.join("ico81920.ply");
    let m = phongrt::scene::procedural::icosphere(6);
    let positions: Vec<Vec3> = m.positions.iter().map(|p| p.as_vec3()).collect();
    phongrt::export::write_ply(&big, &positions, &[], &m.faces).unwrap();
    let meshes = [
        (hard().join("meshes/cube.ply"), "cube, 12 triangles"),
        (
            hard().join("meshes/ico1280.ply"),
            "icosphere, 1280 triangles",
        ),
        (big.clone(), "icosphere, 81920 triangles"),
    ];
    for (file, label) in meshes {
        let data = phongrt::scene::mesh_file::load_mesh(&file).unwrap();
        let mesh = phongrt::geometry::Mesh {
            positions: data.positions.iter().map(|p| p.as_vec3()).collect(),
            faces: data.faces.clone(),
            ..Default::default()
        };
        let geometry = Geometry::build(&[], std::slice::from_ref(&mesh));
        let mut targets: Vec<Vec3> = vec![Vec3::X, -Vec3::Y, Vec3::new(1.0, 1.0, 0.0), Vec3::ONE];
        // Every vertex and edge midpoint as a view direction: the center pixel aims at it.
        for f in &mesh.faces {
            let p = f.map(|i| mesh.positions[i as usize]);
            targets.extend(p);
            targets.extend([
                (p[0] + p[1]) * 0.5,
                (p[1] + p[2]) * 0.5,
                (p[2] + p[0]) * 0.5,
            ]);
            if targets.len() > 400 {
                break;
            }
        }
        let mut total = 0;
        let mut rays = 0;
        for (k, t) in targets.iter().enumerate() {
            let eye = if k % 2 == 0 {
                Vec3::ZERO
            } else {
                Vec3::new(0.01, -0.02, 0.03)
            };
            let (size, samples) = if k < 4 { (33, 64) } else { (3, 1) };
            total += leaked_rays(&geometry, eye, *t, size, samples);
            rays += (size * size * samples) as usize;
        }
        // Rays from the center straight through every vertex and edge midpoint.
        for f in &mesh.faces {
            let p = f.map(|i| mesh.positions[i as usize]);
            for q in [p[0], p[1], p[2], (p[0] + p[1]) * 0.5, (p[1] + p[2]) * 0.5] {
                let ray = phongrt::geometry::Ray::new(Vec3::ZERO, q.normalize(), f32::INFINITY);
                rays += 1;
                if geometry.closest_hit(&ray).is_none() {
                    total += 1;
                }
            }
        }
        eprintln!("inside {label}: {total} of {rays} rays leaked");
        assert_eq!(total, 0, "{label}: {total} rays leaked");
    }
    // And the shipped scene through the renderer: no background pixel.
    let sc = scene(description("inside_cube"));
    for samples in [1, 64] {
        let mut s = sc.clone();
        s.film.samples = samples;
        let image = render_scene(&s);
        let background = image.pixels.iter().filter(|p| **p == Vec3::ZERO).count();
        assert_eq!(background, 0, "{samples} spp");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A light inside a closed cube reaches every point of its inside, so every pixel of the camera
/// inside it is lit: above the ambient term `ka` · ambient = 0.2 by at least the smallest
/// unshadowed diffuse term, kd · cos θ / d² ≥ 0.5 · 0.5 / 1.84³ ≈ 0.040 at the corner of the
/// face y = 1 farthest from the light at (0.3, 0.5, 0.2). At one sample, pixel centers, the
/// middle row and column run exactly through the edges when the camera looks at a corner; there
/// a hit point rounded past the edge lies outside the neighboring face, and a shadow ray that
/// starts there crosses it. Every corner, at three scales and offsets.
#[test]
fn a_light_inside_a_cube_reaches_its_edges() {
    let mut shadowed = Vec::new();
    for (s, offset) in [
        (1.0, DVec3::ZERO),
        (1e-3, DVec3::new(2e-3, -1e-3, 5e-4)),
        (1e3, DVec3::new(3e3, 1e3, -2e3)),
    ] {
        for corner in 0..8 {
            let mut d = description("inside_cube");
            let sign = |bit: i32| if corner & bit == 0 { 1.0 } else { -1.0 };
            d.camera.look_at = (sign(1), sign(2), sign(4));
            d.camera.up = Some(if corner & 2 == 0 {
                (0.0, 1.0, 0.0)
            } else {
                (0.0, -1.0, 0.0)
            });
            let image = render_scene(&scene(moved(d, s, offset)));
            let dark = image
                .pixels
                .iter()
                .filter(|p| !p.cmpgt(Vec3::splat(0.2 + 0.03)).all())
                .count();
            if dark > 0 {
                shadowed.push(format!("scale {s}, corner {corner}: {dark} pixels"));
            }
        }
    }
    assert!(shadowed.is_empty(), "shadowed: {shadowed:?}");
}

#[test]
fn camera_inside_a_sphere_sees_only_the_sphere() {
    let sc = scene(description("inside_sphere"));
    let geometry = Geometry::build(&sc.spheres, &sc.meshes);
    let camera = Camera::perspective(&sc.camera, sc.film.width, sc.film.height);
    for y in 0..sc.film.height {
        for x in 0..sc.film.width {
            let hit = geometry.closest_hit(&camera.ray(x as f32 + 0.5, y as f32 + 0.5));
            assert!(
                hit.is_some_and(|h| h.t > 1.0),
                "pixel ({x}, {y}) missed the enclosing sphere"
            );
        }
    }
    let image = render_scene(&sc);
    assert!(
        image
            .pixels
            .iter()
            .all(|p| p.is_finite() && p.max_element() > 0.0)
    );
}

/// The f64 closest hit of a ray with spheres, and how close it came to grazing any of them
/// (|closest approach − radius| / radius), for skipping ambiguous pixels.
fn f64_spheres(o: DVec3, d: DVec3, spheres: &[(DVec3, f64)]) -> (Option<(f64, usize)>, f64) {
    let mut best: Option<(f64, usize)> = None;
    let mut margin = f64::INFINITY;
    for (i, &(c, r)) in spheres.iter().enumerate() {
        let oc = o - c;
        let b = oc.dot(d);
        let closest = (oc - b * d).length();
        margin = margin.min((closest - r).abs() / r);
        let disc = r * r - closest * closest;
        if disc < 0.0 {
            continue;
        }
        let t = -b - disc.sqrt();
        let t = if t > 1e-9 * (1.0 + oc.length()) {
            t
        } else {
            -b + disc.sqrt()
        };
        if t > 1e-9 * (1.0 + oc.length()) && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, i));
        }
    }
    (best, margin)
}

#[test]
fn huge_and_tiny_spheres_have_no_holes_or_speckles() {
    // scenes/hard/sphere_sizes.ron at one sample per pixel, every pixel checked in f64.
    let mut d = description("sphere_sizes");
    d.film.samples = Some(1);
    let sc = scene(d);
    let image = render_scene(&sc);
    let (w, h) = (sc.film.width, sc.film.height);
    let camera = TestCamera::new(
        DVec3::new(0.0, 1.0, 4.0),
        DVec3::new(0.0, 0.5, 0.0),
        DVec3::Y,
        50.0,
        w,
        h,
    );
    let spheres = [
        (DVec3::new(0.0, -1e6, 0.0), 1e6),
        (DVec3::new(0.0, 1.0, 0.0), 1.0),
        (DVec3::new(0.0, 0.99975, 3.999), 1e-4),
    ];
    let light = DVec3::new(2.0, 6.0, 3.0);
    let (mut checked, mut ground_lit, mut ground_shadowed, mut tiny) = (0, 0, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let d = camera.direction(x, y);
            let (hit, margin) = f64_spheres(camera.eye, d, &spheres);
            if margin < 1e-3 {
                continue;
            }
            let got = image.get(x, y);
            assert!(got.is_finite());
            let Some((t, i)) = hit else {
                assert_eq!(got, Vec3::ZERO, "pixel ({x}, {y}) should be background");
                continue;
            };
            let p = camera.eye + t * d;
            let to_light = (light - p).normalize();
            let n = (p - spheres[i].0).normalize();
            let (blocker, shadow_margin) =
                f64_spheres(p + n * 1e-9 * (1.0 + p.length()), to_light, &spheres);
            if shadow_margin < 1e-3 || n.dot(to_light) < 1e-3 {
                continue;
            }
            let shadowed = blocker.is_some();
            checked += 1;
            match (i, shadowed) {
                (0, false) => ground_lit += 1,
                (0, true) => ground_shadowed += 1,
                (2, _) => tiny += 1,
                _ => {}
            }
            if shadowed {
                assert_eq!(
                    got,
                    Vec3::ZERO,
                    "pixel ({x}, {y}) on sphere {i} should be in shadow"
                );
            } else {
                assert!(
                    got.max_element() > 0.0,
                    "pixel ({x}, {y}) on sphere {i} should be lit (speckle)"
                );
            }
        }
    }
    eprintln!(
        "sphere sizes: {checked} pixels checked ({ground_lit} lit ground, {ground_shadowed} shadowed ground, {tiny} on the 1e-4 sphere)"
    );
    assert!(ground_lit > 1000 && ground_shadowed > 50 && tiny >= 1);
}

#[test]
fn a_far_sphere_renders_like_a_near_one() {
    // A unit sphere 100 away and a 1000-unit sphere 1e5 away fill the same part of the view.
    let text = |dist: f64, r: f64| {
        format!(
            "Scene(camera: (position: (0.0, 0.0, {dist}), look_at: (0.0, 0.0, 0.0), fov: 1.5),
                   film: (width: 64, height: 64, samples: 4),
                   materials: {{ \"m\": (kd: (0.6, 0.5, 0.4), ks: (0.4, 0.4, 0.4), exponent: 30.0) }},
                   objects: [ Sphere(center: (0.0, 0.0, 0.0), radius: {r}, material: \"m\") ],
                   lights: [ Directional(direction: (-0.5, -0.4, -1.0), color: (1.0, 1.0, 1.0)) ])"
        )
    };
    let near = render_scene(&common::scene_from(&text(100.0, 1.0)));
    let far = render_scene(&common::scene_from(&text(1e5, 1e3)));
    let m = compare(&far, &near).unwrap();
    eprintln!(
        "far sphere: relMSE {:.2e}, bad {:.4}%",
        m.rel_mse,
        m.bad_pixel_share * 100.0
    );
    assert!(m.rel_mse <= 1e-4 && m.bad_pixel_share <= 1e-3, "{m:?}");
    assert!(far.pixels.iter().all(|p| p.is_finite()));
}

#[test]
fn a_light_on_a_surface_neither_shadows_it_nor_leaks_through_a_wall() {
    // The light sits on the top of the sphere: its cap is lit exactly as without shadows.
    let sc = scene(description("light_on_surface"));
    let on = render_scene(&sc);
    let off = render_scene(&scene(without_shadows(description("light_on_surface"))));
    let geometry = Geometry::build(&sc.spheres, &sc.meshes);
    let camera = Camera::perspective(&sc.camera, sc.film.width, sc.film.height);
    let mut sphere_pixels = 0;
    for y in 0..sc.film.height {
        for x in 0..sc.film.width {
            let all_sphere = (0..sc.film.samples).all(|k| {
                let (u, v) = phongrt::render::sampler::sample_offset(x, y, k, sc.film.samples);
                matches!(
                    geometry
                        .closest_hit(&camera.ray(x as f32 + u, y as f32 + v))
                        .map(|h| h.kind),
                    Some(HitKind::Sphere(_))
                )
            });
            if all_sphere {
                sphere_pixels += 1;
                assert_eq!(
                    on.get(x, y),
                    off.get(x, y),
                    "sphere pixel ({x}, {y}) shadowed by itself"
                );
            }
        }
    }
    assert!(sphere_pixels > 1000);
    // A light 1e-3 inside a closed cube's wall: nothing outside the cube is lit.
    let leak = common::scene_from(&format!(
        "Scene(camera: (position: (3.0, 2.0, 4.0), look_at: (0.0, 0.0, 0.0), fov: 40.0),
               film: (width: 64, height: 64, samples: 4),
               materials: {{ \"m\": (kd: (0.8, 0.8, 0.8), ks: (0.5, 0.5, 0.5), exponent: 5.0) }},
               objects: [ Mesh(path: \"{}\", material: \"m\", shading: Flat) ],
               lights: [ Point(position: (0.3, 0.999, 0.2), color: (10.0, 10.0, 10.0), falloff: InverseSquare) ])",
        hard().join("meshes/cube.ply").display()
    ));
    let image = render_scene(&leak);
    let lit = image
        .pixels
        .iter()
        .filter(|p| p.max_element() > 0.0)
        .count();
    assert_eq!(
        lit, 0,
        "{lit} pixels outside the cube lit by the light inside"
    );
}

#[test]
fn degenerate_input_never_gives_nan_and_is_counted() {
    let sc = scene(description("degenerate"));
    assert!(
        sc.warnings.iter().any(|w| w.contains("2 vertex normals")),
        "{:?}",
        sc.warnings
    );
    let geometry = Geometry::build(&sc.spheres, &sc.meshes);
    assert_eq!(geometry.mesh_stats.degenerate_triangles, 4);
    let image = render_scene(&sc);
    assert!(
        image
            .pixels
            .iter()
            .all(|p| p.is_finite() && p.min_element() >= 0.0)
    );
    // The center ray is (0, 0, −1) exactly (zero x and y components); it meets the quad at
    // (0, 0, −1) head-on under the light at the eye: (1e6 / 6²)·(kd + ks·1^10000).
    let mut one = sc.clone();
    one.film.samples = 1;
    let center = render_scene(&one).get(40, 30);
    let expected = 1e6 / 36.0 * 1.5;
    assert!(
        ((center.x as f64) - expected).abs() / expected < 1e-2,
        "{center} vs {expected}"
    );
    // Exponent 0: the left sphere's specular term is ks wherever n·l > 0.
    assert!(image.get(20, 30).x > 1e4);
}

#[test]
fn contact_shadows_are_where_geometry_puts_them() {
    let mut d = description("contact");
    d.film.samples = Some(1);
    let sc = scene(d);
    let image = render_scene(&sc);
    let (w, h) = (sc.film.width, sc.film.height);
    let camera = TestCamera::new(
        DVec3::new(0.0, 3.0, 6.0),
        DVec3::new(0.0, 0.5, 0.0),
        DVec3::Y,
        50.0,
        w,
        h,
    );
    let spheres = [
        (DVec3::new(-1.5, 1.0, 0.0), 1.0),
        (DVec3::new(0.8, 0.6, 0.0), 0.6),
        (DVec3::new(2.0, 0.6, 0.0), 0.6),
    ];
    let l = -DVec3::new(0.5, -1.0, -0.3).normalize();
    let (mut checked, mut near_contact) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let d = camera.direction(x, y);
            let (hit, margin) = f64_spheres(camera.eye, d, &spheres);
            if margin < 2e-3 {
                continue;
            }
            let floor_t = if d.y < 0.0 {
                -camera.eye.y / d.y
            } else {
                f64::INFINITY
            };
            let (p, n) = match hit {
                Some((t, i)) if t < floor_t => {
                    let p = camera.eye + t * d;
                    (p, (p - spheres[i].0).normalize())
                }
                _ if floor_t.is_finite() => (camera.eye + floor_t * d, DVec3::Y),
                _ => continue,
            };
            if p.x.abs() > 19.0 || p.z.abs() > 19.0 {
                continue;
            }
            let nl = n.dot(l);
            let (blocker, shadow_margin) = f64_spheres(p + n * 1e-9, l, &spheres);
            if shadow_margin < 2e-3 || nl.abs() < 2e-3 {
                continue;
            }
            let expected = if blocker.is_none() && nl > 0.0 {
                0.6 * nl
            } else {
                0.0
            };
            let got = image.get(x, y).x as f64;
            assert!(
                (got - expected).abs() < 1e-4,
                "pixel ({x}, {y}) at {p}: {got} vs {expected}"
            );
            checked += 1;
            // Within 0.3 of a contact point (floor under a sphere, or between the two spheres).
            let contacts = [
                DVec3::new(-1.5, 0.0, 0.0),
                DVec3::new(0.8, 0.0, 0.0),
                DVec3::new(2.0, 0.0, 0.0),
                DVec3::new(1.4, 0.6, 0.0),
            ];
            if contacts.iter().any(|c| (p - *c).length() < 0.3) {
                near_contact += 1;
            }
        }
    }
    eprintln!(
        "contact: {checked} pixels match the f64 geometry, {near_contact} of them within 0.3 of a contact point"
    );
    assert!(
        checked > 15_000 && near_contact > 20,
        "{checked} {near_contact}"
    );
}
