//! Mesh transforms: `transform: [Scale((2.0, 2.0, 2.0)), Rotate(axis: (0.0, 1.0, 0.0), degrees: 30.0),
//! Translate((0.0, 0.5, 0.0))]`, applied in the order written, in f64.

use glam::{DMat3, DMat4, DQuat, DVec3};

use super::description::TransformDescription;

/// The matrix that applies `steps` in order (the first step is applied first). Fails with the
/// index and reason of the first step that is not invertible.
pub fn compose(steps: &[TransformDescription]) -> Result<DMat4, (usize, String)> {
    let mut m = DMat4::IDENTITY;
    for (i, step) in steps.iter().enumerate() {
        let step = match *step {
            TransformDescription::Scale((x, y, z)) => {
                if x == 0.0 || y == 0.0 || z == 0.0 {
                    return Err((i, format!("Scale(({x}, {y}, {z})) has a zero factor")));
                }
                DMat4::from_scale(DVec3::new(x, y, z))
            }
            TransformDescription::Rotate {
                axis: (x, y, z),
                degrees,
            } => {
                let Some(axis) = DVec3::new(x, y, z).try_normalize() else {
                    return Err((i, "Rotate has a zero-length axis".to_string()));
                };
                // libm rather than the system's sin and cos, whose last bits can depend on the CPU.
                let (sin, cos) = libm::sincos(0.5 * degrees.to_radians());
                let v = axis * sin;
                DMat4::from_quat(DQuat::from_xyzw(v.x, v.y, v.z, cos))
            }
            TransformDescription::Translate((x, y, z)) => {
                DMat4::from_translation(DVec3::new(x, y, z))
            }
        };
        m = step * m;
    }
    Ok(m)
}

/// The matrix that maps normals under `m`: the inverse transpose of its linear part.
pub fn normal_matrix(m: &DMat4) -> DMat3 {
    DMat3::from_mat4(*m).inverse().transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_apply_in_order() {
        let m = compose(&[
            TransformDescription::Scale((2.0, 2.0, 2.0)),
            TransformDescription::Rotate {
                axis: (0.0, 1.0, 0.0),
                degrees: 90.0,
            },
            TransformDescription::Translate((0.0, 1.0, 0.0)),
        ])
        .unwrap();
        // x̂ → scale 2x̂ → rotate 90° about y: −2ẑ → translate: (0, 1, −2).
        let p = m.transform_point3(DVec3::X);
        assert!((p - DVec3::new(0.0, 1.0, -2.0)).length() < 1e-12, "{p}");
    }

    #[test]
    fn normals_stay_perpendicular_under_non_uniform_scale() {
        let m = compose(&[TransformDescription::Scale((1.0, 4.0, 1.0))]).unwrap();
        // The plane x + y = 1 has normal (1, 1, 0); its tangent (1, −1, 0) maps to (1, −4, 0).
        let n = normal_matrix(&m) * DVec3::new(1.0, 1.0, 0.0);
        let t = m.transform_vector3(DVec3::new(1.0, -1.0, 0.0));
        assert!(n.dot(t).abs() < 1e-12);
    }
}
