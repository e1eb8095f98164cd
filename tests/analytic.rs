//! Pixels whose value the shading formula gives in closed form, computed here in f64
//! independently of the renderer, and checked against rendered images.

mod common;

use common::{TestCamera, diff, render_text};
use glam::DVec3;

const KD: DVec3 = DVec3::new(0.6, 0.4, 0.2);
const KS: DVec3 = DVec3::new(0.3, 0.3, 0.3);

/// A unit sphere at the origin seen head-on from (0, 0, 5) with one light at `light` (RON).
fn head_on(light: &str, ambient: &str) -> phongrt::image::Image {
    render_text(&format!(
        "Scene(camera: (position: (0.0, 0.0, 5.0), look_at: (0.0, 0.0, 0.0), fov: 30.0),
               film: (width: 65, height: 65, samples: 1), ambient: {ambient},
               materials: {{ \"m\": (ka: (0.5, 0.25, 1.0), kd: (0.6, 0.4, 0.2), ks: (0.3, 0.3, 0.3), exponent: 20.0) }},
               objects: [ Sphere(center: (0.0, 0.0, 0.0), radius: 1.0, material: \"m\") ],
               lights: [ {light} ])"
    ))
}

#[test]
fn head_on_sphere_center_pixel_for_each_falloff() {
    // At the center pixel: n = v = l = +z, r·v = 1, d = 4 from a light at the eye.
    let cases: [(&str, f64); 3] = [
        (
            "Point(position: (0.0, 0.0, 5.0), color: (2.0, 3.0, 4.0))",
            1.0,
        ),
        (
            "Point(position: (0.0, 0.0, 5.0), color: (2.0, 3.0, 4.0), falloff: InverseSquare)",
            1.0 / 16.0,
        ),
        (
            "Point(position: (0.0, 0.0, 5.0), color: (2.0, 3.0, 4.0), falloff: Attenuation(constant: 1.0, linear: 0.5, quadratic: 0.25))",
            1.0 / (1.0 + 0.5 * 4.0 + 0.25 * 16.0),
        ),
    ];
    for (light, att) in cases {
        let image = head_on(light, "(0.0, 0.0, 0.0)");
        let expected = DVec3::new(2.0, 3.0, 4.0) * att * (KD + KS);
        let got = image.get(32, 32);
        assert!(diff(got, expected) < 1e-4, "{light}: {got} vs {expected}");
    }
}

#[test]
fn directional_light_and_ambient_add() {
    let image = head_on(
        "Directional(direction: (0.0, 0.0, -1.0), color: (1.0, 1.0, 1.0))",
        "(0.2, 0.2, 0.2)",
    );
    let expected = DVec3::new(0.5, 0.25, 1.0) * 0.2 + KD + KS;
    assert!(
        diff(image.get(32, 32), expected) < 1e-4,
        "{}",
        image.get(32, 32)
    );
}

#[test]
fn ambient_only() {
    let image = render_text(
        "Scene(camera: (position: (0.0, 0.0, 5.0), look_at: (0.0, 0.0, 0.0), fov: 30.0),
               film: (width: 33, height: 33), ambient: (0.2, 0.4, 0.8), background: (0.1, 0.0, 0.3),
               materials: { \"m\": (ka: (0.5, 0.25, 1.0), kd: (0.6, 0.4, 0.2)) },
               objects: [ Sphere(center: (0.0, 0.0, 0.0), radius: 1.0, material: \"m\") ])",
    );
    assert!(diff(image.get(16, 16), DVec3::new(0.1, 0.1, 0.8)) < 1e-6);
    assert!(diff(image.get(0, 0), DVec3::new(0.1, 0.0, 0.3)) < 1e-6);
}

#[test]
fn off_center_pixels_follow_the_formula() {
    // Every sphere pixel of the head-on view, with a point light off to the side.
    let (w, h) = (65, 65);
    let light = DVec3::new(2.0, 3.0, 4.0);
    let image = head_on(
        "Point(position: (2.0, 3.0, 4.0), color: (10.0, 10.0, 10.0), falloff: InverseSquare)",
        "(0.0, 0.0, 0.0)",
    );
    let camera = TestCamera::new(DVec3::new(0.0, 0.0, 5.0), DVec3::ZERO, DVec3::Y, 30.0, w, h);
    let mut checked = 0;
    for y in 0..h {
        for x in 0..w {
            let d = camera.direction(x, y);
            let Some((p, disc)) = common::unit_sphere_hit(camera.eye, d) else {
                continue;
            };
            if disc < 0.02 {
                continue; // too close to the silhouette to call
            }
            let n = p.normalize();
            let v = -d;
            let to_light = light - p;
            let dist = to_light.length();
            let l = to_light / dist;
            let nl = n.dot(l);
            let expected = if nl > 0.0 {
                let r = 2.0 * nl * n - l;
                DVec3::splat(10.0 / (dist * dist)) * (KD * nl + KS * r.dot(v).max(0.0).powf(20.0))
            } else {
                DVec3::ZERO
            };
            let got = image.get(x, y);
            assert!(
                diff(got, expected) < 2e-4,
                "pixel ({x}, {y}): {got} vs {expected}"
            );
            checked += 1;
        }
    }
    assert!(checked > 500, "{checked}");
}

/// The expected color of the plane y = 0 (kd 0.5, ks 0) lit by a spot at `s` pointing down.
fn spot_expected(p: DVec3, s: DVec3, cutoff: f64, beam: f64) -> (DVec3, f64) {
    let to_light = s - p;
    let d = to_light.length();
    let l = to_light / d;
    let theta = (-l).dot(DVec3::NEG_Y).clamp(-1.0, 1.0).acos().to_degrees();
    let spot = if theta <= beam {
        1.0
    } else if theta >= cutoff {
        0.0
    } else {
        (cutoff - theta) / (cutoff - beam)
    };
    (DVec3::splat(20.0 * spot / (d * d) * 0.5 * l.y), theta)
}

#[test]
fn spot_inside_ramp_and_outside() {
    let (w, h) = (80, 60);
    let image = render_text(
        "Scene(camera: (position: (0.0, 6.0, 6.0), look_at: (0.0, 0.0, 0.0), fov: 60.0),
               film: (width: 80, height: 60),
               materials: { \"m\": (kd: (0.5, 0.5, 0.5)) },
               objects: [ Mesh(path: \"plane.obj\", material: \"m\") ],
               lights: [ Spot(position: (0.5, 3.0, 0.0), direction: (0.0, -1.0, 0.0), color: (20.0, 20.0, 20.0),
                              cutoff: 30.0, beam: 15.0, falloff: InverseSquare) ])",
    );
    let camera = TestCamera::new(DVec3::new(0.0, 6.0, 6.0), DVec3::ZERO, DVec3::Y, 60.0, w, h);
    let s = DVec3::new(0.5, 3.0, 0.0);
    let (mut inside, mut ramp, mut outside) = (0, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let d = camera.direction(x, y);
            if d.y >= -1e-3 {
                continue;
            }
            let p = camera.eye + (-camera.eye.y / d.y) * d;
            if p.x.abs() > 19.0 || p.z.abs() > 19.0 {
                continue;
            }
            let (expected, theta) = spot_expected(p, s, 30.0, 15.0);
            match theta {
                t if t < 15.0 => inside += 1,
                t if t < 30.0 => ramp += 1,
                _ => outside += 1,
            }
            let got = image.get(x, y);
            assert!(
                diff(got, expected) < 1e-4,
                "pixel ({x}, {y}) at θ = {theta:.2}°: {got} vs {expected}"
            );
        }
    }
    assert!(
        inside > 50 && ramp > 50 && outside > 50,
        "{inside} {ramp} {outside}"
    );
}

#[test]
fn sphere_shadows_a_plane_where_geometry_says() {
    // A directional light straight down; the shadow of the sphere (center (0, 1, 0), radius 0.5)
    // on y = 0 is the disc x² + z² < 0.25.
    let (w, h) = (96, 72);
    let image = render_text(
        "Scene(camera: (position: (0.0, 5.0, 5.0), look_at: (0.0, 0.0, 0.0), fov: 40.0),
               film: (width: 96, height: 72),
               materials: { \"m\": (kd: (0.5, 0.5, 0.5)) },
               objects: [ Mesh(path: \"plane.obj\", material: \"m\"),
                          Sphere(center: (0.0, 1.0, 0.0), radius: 0.5, material: \"m\") ],
               lights: [ Directional(direction: (0.0, -1.0, 0.0), color: (1.0, 1.0, 1.0)) ])",
    );
    let camera = TestCamera::new(DVec3::new(0.0, 5.0, 5.0), DVec3::ZERO, DVec3::Y, 40.0, w, h);
    let (mut shadowed, mut lit) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let d = camera.direction(x, y);
            if d.y >= -1e-3 {
                continue;
            }
            // Skip pixels whose camera ray meets the sphere.
            let oc = camera.eye - DVec3::new(0.0, 1.0, 0.0);
            let b = oc.dot(d);
            if b * b - (oc.length_squared() - 0.25) > -0.01 {
                continue;
            }
            let p = camera.eye + (-camera.eye.y / d.y) * d;
            let r = (p.x * p.x + p.z * p.z).sqrt();
            if (r - 0.5).abs() < 0.03 {
                continue; // the shadow's edge, within a pixel's footprint
            }
            let expected = if r < 0.5 { 0.0 } else { 0.5 };
            if r < 0.5 {
                shadowed += 1;
            } else {
                lit += 1;
            }
            let got = image.get(x, y);
            assert!(
                diff(got, DVec3::splat(expected)) < 1e-5,
                "pixel ({x}, {y}), r = {r:.3}: {got}"
            );
        }
    }
    assert!(shadowed > 30 && lit > 1000, "{shadowed} {lit}");
}
