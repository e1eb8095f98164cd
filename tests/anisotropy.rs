//! Anisotropic Phong highlights (notes §1.4: the exponent depends on the parameterization):
//! equal exponents are exactly the isotropic lobe, and unequal ones stretch the highlight along
//! the direction whose exponent is smaller.

mod common;

use phongrt::image::Image;

/// A sphere lit and seen from the front, with `exponents` for its highlight.
fn sphere(exponents: &str) -> Image {
    common::render_text(&format!(
        r#"Scene(
            camera: (position: (0.0, 0.0, 5.0), look_at: (0.0, 0.0, 0.0), fov: 30.0),
            film: (width: 96, height: 96, samples: 1),
            materials: {{ "s": (kd: (0.0, 0.0, 0.0), ks: (1.0, 1.0, 1.0), {exponents}) }},
            objects: [ Sphere(center: (0.0, 0.0, 0.0), radius: 1.0, material: "s") ],
            lights: [ Directional(direction: (0.0, 0.0, -1.0), color: (1.0, 1.0, 1.0)) ],
        )"#
    ))
}

/// How many pixels of the middle row and of the middle column are brighter than `level`.
fn extents(image: &Image, level: f32) -> (usize, usize) {
    let mid = image.width / 2;
    let row = (0..image.width)
        .filter(|&x| image.get(x, mid).x > level)
        .count();
    let column = (0..image.height)
        .filter(|&y| image.get(mid, y).x > level)
        .count();
    (row, column)
}

#[test]
fn equal_exponents_are_the_isotropic_highlight_bit_for_bit() {
    let isotropic = sphere("exponent: 30.0");
    let equal = sphere("exponent: 30.0, exponent_v: 30.0");
    assert_eq!(isotropic.pixels, equal.pixels);
}

#[test]
fn the_highlight_stretches_along_the_smaller_exponent() {
    // On a sphere u runs around the vertical axis (across the image), v from pole to pole.
    let isotropic = extents(&sphere("exponent: 60.0"), 0.5);
    let wide = extents(&sphere("exponent: 5.0, exponent_v: 300.0"), 0.5);
    let tall = extents(&sphere("exponent: 300.0, exponent_v: 5.0"), 0.5);
    assert!(
        (isotropic.0 as i64 - isotropic.1 as i64).abs() <= 1,
        "{isotropic:?}"
    );
    assert!(wide.0 > 2 * wide.1, "stretched across: {wide:?}");
    assert!(tall.1 > 2 * tall.0, "stretched up and down: {tall:?}");
}

#[test]
fn on_a_mesh_the_u_direction_comes_from_its_texture_coordinates() {
    // The quad y = 0 with u along +x and v along −z, seen and lit from straight above: a
    // pixel's half vector leans toward the camera, along x in the middle row and along z in
    // the middle column, so the highlight is wide along whichever has the smaller exponent.
    let dir = common::dir_with_uv_quad("anisotropy-mesh");
    let render = |exponents: &str| {
        common::render_scene(&common::scene_in(
            &dir,
            &format!(
                r#"Scene(
                    camera: (position: (0.0, 2.0, 0.0), look_at: (0.0, 0.0, 0.0), up: (0.0, 0.0, -1.0), fov: 50.0),
                    film: (width: 64, height: 64, samples: 1),
                    materials: {{ "m": (kd: (0.0, 0.0, 0.0), ks: (1.0, 1.0, 1.0), {exponents}) }},
                    objects: [ Mesh(path: "quad.obj", material: "m") ],
                    lights: [ Directional(direction: (0.0, -1.0, 0.0), color: (1.0, 1.0, 1.0)) ],
                )"#
            ),
        ))
    };
    let wide_in_u = extents(&render("exponent: 20.0, exponent_v: 2000.0"), 0.5);
    let wide_in_v = extents(&render("exponent: 2000.0, exponent_v: 20.0"), 0.5);
    assert!(
        wide_in_u.0 > 2 * wide_in_u.1 && wide_in_u.1 > 0,
        "u along x, the image's rows: {wide_in_u:?}"
    );
    assert!(
        wide_in_v.1 > 2 * wide_in_v.0,
        "v along z, the image's columns: {wide_in_v:?}"
    );
    assert_eq!(
        render("exponent: 300.0").pixels,
        render("exponent: 300.0, exponent_v: 300.0").pixels
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
