//! Textured materials against values computed here in f64 from the documented conventions:
//! (u, v) from OBJ `vt` on a plane and latitude-longitude on a sphere, sRGB decoded to linear,
//! bilinear filtering with repeat wrapping, v = 1 at the image's top row.

mod common;

use std::path::PathBuf;

use glam::{DVec2, DVec3};

/// A 4×3 texture with a different color in every texel, as sRGB bytes, row 0 at the top.
const WIDTH: u32 = 4;
const HEIGHT: u32 = 3;
fn texel_bytes(i: u32, j: u32) -> [u8; 3] {
    [
        (30 + 60 * i) as u8,
        (20 + 100 * j) as u8,
        (200 - 40 * i - 30 * j) as u8,
    ]
}

fn srgb_to_linear(v: f64) -> f64 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// The texture at `uv`, bilinear with repeat wrapping, in f64.
fn expected_texture(uv: DVec2) -> DVec3 {
    let (w, h) = (WIDTH as f64, HEIGHT as f64);
    let (x, y) = (uv.x * w - 0.5, (1.0 - uv.y) * h - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let texel = |i: f64, j: f64| {
        let (i, j) = (i.rem_euclid(w) as u32, j.rem_euclid(h) as u32);
        let b = texel_bytes(i, j);
        DVec3::new(b[0] as f64, b[1] as f64, b[2] as f64).map(|c| srgb_to_linear(c / 255.0))
    };
    let (fx, fy) = (x - x0, y - y0);
    let top = texel(x0, y0) * (1.0 - fx) + texel(x0 + 1.0, y0) * fx;
    let bottom = texel(x0, y0 + 1.0) * (1.0 - fx) + texel(x0 + 1.0, y0 + 1.0) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// A directory holding the texture and a unit quad on y = 0 with u = (x+1)/2, v = (1−z)/2.
fn assets(name: &str) -> PathBuf {
    let dir = common::dir_with_uv_quad(&format!("textures-{name}"));
    let mut image = image::RgbImage::new(WIDTH, HEIGHT);
    for (i, j, p) in image.enumerate_pixels_mut() {
        *p = image::Rgb(texel_bytes(i, j));
    }
    image.save(dir.join("texels.png")).unwrap();
    dir
}

#[test]
fn a_textured_plane_shows_the_bilinear_texture_at_each_pixel() {
    let dir = assets("plane");
    // Looking straight down; the light falls straight down, so each pixel is kd(uv) exactly.
    let scene = common::scene_in(
        &dir,
        r#"Scene(
            camera: (position: (0.0, 2.0, 0.0), look_at: (0.0, 0.0, 0.0), up: (0.0, 0.0, -1.0), fov: 60.0),
            film: (width: 40, height: 30, samples: 1),
            materials: { "t": (kd: Texture(path: "texels.png")) },
            objects: [ Mesh(path: "quad.obj", material: "t") ],
            lights: [ Directional(direction: (0.0, -1.0, 0.0), color: (1.0, 1.0, 1.0)) ],
        )"#,
    );
    let image = common::render_scene(&scene);
    let camera = common::TestCamera::new(
        DVec3::new(0.0, 2.0, 0.0),
        DVec3::ZERO,
        DVec3::new(0.0, 0.0, -1.0),
        60.0,
        40,
        30,
    );
    let mut checked = 0;
    for y in 0..30 {
        for x in 0..40 {
            let d = camera.direction(x, y);
            let hit = camera.eye + d * (-camera.eye.y / d.y);
            if hit.x.abs() > 0.98 || hit.z.abs() > 0.98 {
                continue;
            }
            let uv = DVec2::new((hit.x + 1.0) / 2.0, (1.0 - hit.z) / 2.0);
            let expected = expected_texture(uv);
            let error = common::diff(image.get(x, y), expected);
            assert!(
                error < 1e-4,
                "({x}, {y}) uv {uv}: {} vs {expected}",
                image.get(x, y)
            );
            checked += 1;
        }
    }
    assert!(checked > 700, "{checked}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_textured_sphere_is_mapped_by_latitude_and_longitude() {
    let dir = assets("sphere");
    let scene = common::scene_in(
        &dir,
        r#"Scene(
            camera: (position: (0.0, 0.0, 5.0), look_at: (0.0, 0.0, 0.0), fov: 30.0),
            film: (width: 48, height: 48, samples: 1),
            materials: { "t": (kd: Texture(path: "texels.png")) },
            objects: [ Sphere(center: (0.0, 0.0, 0.0), radius: 1.0, material: "t") ],
            lights: [ Directional(direction: (0.0, 0.0, -1.0), color: (1.0, 1.0, 1.0)) ],
        )"#,
    );
    let image = common::render_scene(&scene);
    let camera = common::TestCamera::new(
        DVec3::new(0.0, 0.0, 5.0),
        DVec3::ZERO,
        DVec3::Y,
        30.0,
        48,
        48,
    );
    let mut checked = 0;
    for y in 0..48 {
        for x in 0..48 {
            let Some((n, _)) = common::unit_sphere_hit(camera.eye, camera.direction(x, y)) else {
                continue;
            };
            // Away from the silhouette and the poles, where u is ill-conditioned.
            if n.z < 0.3 || n.y.abs() > 0.9 {
                continue;
            }
            let phi = (-n.z).atan2(n.x).rem_euclid(std::f64::consts::TAU);
            let uv = DVec2::new(
                phi / std::f64::consts::TAU,
                1.0 - n.y.acos() / std::f64::consts::PI,
            );
            let expected = expected_texture(uv) * n.z;
            let error = common::diff(image.get(x, y), expected);
            assert!(
                error < 2e-3,
                "({x}, {y}) uv {uv}: {} vs {expected}",
                image.get(x, y)
            );
            checked += 1;
        }
    }
    assert!(checked > 600, "{checked}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_jpeg_texture_is_read_and_decoded_from_srgb() {
    // A uniform image survives JPEG's compression exactly (or within a level).
    let dir = common::dir_with_uv_quad("textures-jpeg");
    let image = image::RgbImage::from_pixel(16, 16, image::Rgb([200, 120, 40]));
    image.save(dir.join("plain.jpg")).unwrap();
    let scene = common::scene_in(
        &dir,
        r#"Scene(
            camera: (position: (0.0, 2.0, 0.0), look_at: (0.0, 0.0, 0.0), up: (0.0, 0.0, -1.0), fov: 40.0),
            film: (width: 16, height: 12, samples: 1),
            materials: { "t": (kd: Texture(path: "plain.jpg")) },
            objects: [ Mesh(path: "quad.obj", material: "t") ],
            lights: [ Directional(direction: (0.0, -1.0, 0.0), color: (1.0, 1.0, 1.0)) ],
        )"#,
    );
    let got = common::render_scene(&scene).get(8, 6);
    let expected = DVec3::new(200.0, 120.0, 40.0).map(|c| srgb_to_linear(c / 255.0));
    // One 8-bit level at most, in linear terms.
    assert!(common::diff(got, expected) < 0.01, "{got} vs {expected}");
    std::fs::remove_dir_all(&dir).unwrap();
}
