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
