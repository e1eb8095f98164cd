//! Meshes that take their materials from their OBJ's `.mtl`: `Ka`, `Kd`, `Ks`, `Ns` mean what
//! `ka`, `kd`, `ks`, `exponent` mean in a scene file, and a scene material of the same name
//! replaces the library's.

mod common;

use phongrt::image::Image;

/// A floor whose near half uses the library's `red` and far half its unnamed material, under
/// ambient light (so `Ka` shows) and a directional light at a slant (so `Ks` and `Ns` show).
fn floor(materials: &str) -> Image {
    common::render_text(&format!(
        r#"Scene(
            camera: (position: (0.0, 3.0, 4.0), look_at: (0.0, 0.0, -1.0), fov: 50.0),
            film: (width: 48, height: 36, samples: 4),
            ambient: (0.5, 0.5, 0.5),
            materials: {{ {materials} }},
            objects: [ Mesh(path: "../accepted/meshes/two_materials.obj") ],
            lights: [ Directional(direction: (0.3, -1.0, 0.6), color: (1.0, 1.0, 1.0)) ],
        )"#
    ))
}

#[test]
fn library_coefficients_are_the_scene_file_s_coefficients() {
    let from_library = floor("");
    // The values of tests/accepted/meshes/two_materials.mtl, written as scene materials of the
    // same names (which take the library's place).
    let written = floor(
        r#""red": (ka: (0.1, 0.0, 0.0), kd: (0.8, 0.1, 0.1), ks: (0.3, 0.3, 0.3), exponent: 24.0),
           "(unnamed)": (kd: (0.1, 0.1, 0.8))"#,
    );
    assert_eq!(from_library.pixels, written.pixels);
    // And the library's coefficients do show: down the middle column, red near, blue far.
    let column: Vec<_> = (0..from_library.height)
        .map(|y| from_library.get(24, y))
        .collect();
    let red = column.iter().position(|c| c.x > 4.0 * c.z);
    let blue = column.iter().position(|c| c.z > 4.0 * c.x);
    assert!(
        matches!((blue, red), (Some(b), Some(r)) if b < r),
        "{column:?}"
    );
}

#[test]
fn a_scene_material_replaces_the_library_one_of_its_name_only() {
    let from_library = floor("");
    let green = floor(r#""red": (kd: (0.0, 0.9, 0.0))"#);
    let (w, h) = (from_library.width, from_library.height);
    let (mut changed, mut same) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (from_library.get(x, y), green.get(x, y));
            if a == b {
                same += 1;
            } else {
                changed += 1;
                // Where the red half shows alone, green replaces it.
                if a.x > 4.0 * a.z && a.y < 0.2 {
                    assert!(b.y > b.x, "({x}, {y}): {a} -> {b}");
                }
            }
        }
    }
    // The far (unnamed) half and the background stay as they were.
    assert!(
        changed > 200 && same > 200,
        "{changed} changed, {same} same"
    );
}
