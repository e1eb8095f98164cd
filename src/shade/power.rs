//! libm's `powf` for [`POINT_LANES`] lanes at once, to the bit: the specular power of a
//! fractional exponent (an anisotropic lobe's, `pu cos²φ + pv sin²φ`, nearly always is one).
//!
//! The lanes run the main path of libm's `powf` (FreeBSD's `e_powf.c`): the logarithm of `x` as
//! a rational approximation split into high and low halves, its product with `y`, and 2 to that
//! power by a polynomial, the same f32 and integer operations in the same order, with selects
//! where the scalar code branches, so the loop turns into vector code. A lane off that path
//! (`x` not a positive normal number other than 1, `y` zero, infinite, NaN, ±1, 2 or ½ or above
//! 2²⁷ in size, a result that overflows, underflows or is subnormal) gets libm's `powf` itself.

use super::light::POINT_LANES;

// libm's constants, by their bits as its source gives them.
const BP: [f32; 2] = [1.0, 1.5];
const DP_H: [f32; 2] = [0.0, f32::from_bits(0x3f15_c000)];
const DP_L: [f32; 2] = [0.0, f32::from_bits(0x35d1_cfdc)];
const L1: f32 = f32::from_bits(0x3f19_999a);
const L2: f32 = f32::from_bits(0x3edb_6db7);
const L3: f32 = f32::from_bits(0x3eaa_aaab);
const L4: f32 = f32::from_bits(0x3e8b_a305);
const L5: f32 = f32::from_bits(0x3e6c_3255);
const L6: f32 = f32::from_bits(0x3e53_f142);
const P1: f32 = f32::from_bits(0x3e2a_aaab);
const P2: f32 = f32::from_bits(0xbb36_0b61);
const P3: f32 = f32::from_bits(0x388a_b355);
const P4: f32 = f32::from_bits(0xb5dd_ea0e);
const P5: f32 = f32::from_bits(0x3331_bb4c);
const LG2: f32 = f32::from_bits(0x3f31_7218);
const LG2_H: f32 = f32::from_bits(0x3f31_7200);
const LG2_L: f32 = f32::from_bits(0x35bf_be8c);
const CP: f32 = f32::from_bits(0x3f76_384f);
const CP_H: f32 = f32::from_bits(0x3f76_4000);
const CP_L: f32 = f32::from_bits(0xb8f6_23c6);

/// `libm::powf(x[l], y[l])` for each lane in `used` (a bit each); the other lanes are 1.
#[inline(always)]
// The lane index runs over several arrays at once.
#[allow(clippy::needless_range_loop)]
pub(super) fn powf_lanes(
    x: &[f32; POINT_LANES],
    y: &[f32; POINT_LANES],
    used: u32,
) -> [f32; POINT_LANES] {
    let mut out = [1.0; POINT_LANES];
    let mut off_path = 0u32;
    for l in 0..POINT_LANES {
        let (z, on_path) = main_path(x[l], y[l]);
        out[l] = if (used >> l) & 1 != 0 { z } else { 1.0 };
        off_path |= u32::from(!on_path) << l;
    }
    let mut rest = used & off_path;
    while rest != 0 {
        let l = rest.trailing_zeros() as usize;
        rest &= rest - 1;
        out[l] = libm::powf(x[l], y[l]);
    }
    out
}

/// Keeps the high bits of `v` that `mask` keeps.
#[inline(always)]
fn truncated(v: f32, mask: u32) -> f32 {
    f32::from_bits(v.to_bits() & mask)
}

/// libm's `powf(x, y)` along its main path, and whether `(x, y)` takes that path; where it does
/// not, the value means nothing. No branches: every lane runs all of it.
#[inline(always)]
fn main_path(x: f32, y: f32) -> (f32, bool) {
    let hx = x.to_bits() as i32;
    let hy = y.to_bits() as i32;
    let iy = hy & 0x7fff_ffff;
    // x a positive normal number other than 1 (libm's special cases of x are off the path).
    let x_ok = (0x0080_0000..0x7f80_0000).contains(&hx) && hx != 0x3f80_0000;
    // y nonzero, finite, not ±1, 2 or ½, and |y| ≤ 2²⁷.
    let y_ok =
        iy != 0 && iy <= 0x4d00_0000 && iy != 0x3f80_0000 && hy != 0x4000_0000 && hy != 0x3f00_0000;

    // log2(x) = t1 + t2, as libm computes it for |y| ≤ 2²⁷ and a normal x.
    let ix = hx & 0x7fff_ffff;
    let mut n = (ix >> 23) - 0x7f;
    let j = ix & 0x007f_ffff;
    let mut ix = j | 0x3f80_0000;
    let k = if j <= 0x1c_c471 {
        0
    } else if j < 0x5d_b3d7 {
        1
    } else {
        n += 1;
        ix -= 0x0080_0000;
        0
    };
    let ax = f32::from_bits(ix as u32);
    let (bp, dp_h, dp_l) = (BP[k], DP_H[k], DP_L[k]);
    let u = ax - bp;
    let v = 1.0 / (ax + bp);
    let s = u * v;
    let s_h = truncated(s, 0xffff_f000);
    let t_h = f32::from_bits(
        (((ix as u32 >> 1) & 0xffff_f000) | 0x2000_0000) + 0x0040_0000 + ((k as u32) << 21),
    );
    let t_l = ax - (t_h - bp);
    let s_l = v * ((u - s_h * t_h) - s_h * t_l);
    let mut s2 = s * s;
    let mut r = s2 * s2 * (L1 + s2 * (L2 + s2 * (L3 + s2 * (L4 + s2 * (L5 + s2 * L6)))));
    r += s_l * (s_h + s);
    s2 = s_h * s_h;
    let t_h = truncated(3.0 + s2 + r, 0xffff_f000);
    let t_l = r - ((t_h - 3.0) - s2);
    let u = s_h * t_h;
    let v = s_l * t_h + t_l * s;
    let p_h = truncated(u + v, 0xffff_f000);
    let p_l = v - (p_h - u);
    let z_h = CP_H * p_h;
    let z_l = CP_L * p_h + p_l * CP + dp_l;
    let t = n as f32;
    let t1 = truncated(((z_h + z_l) + dp_h) + t, 0xffff_f000);
    let t2 = z_l - (((t1 - t) - dp_h) - z_h);

    // y · log2(x) = p_h + p_l.
    let y1 = truncated(y, 0xffff_f000);
    let p_l = (y - y1) * t1 + y * t2;
    let mut p_h = y1 * t1;
    let z = p_l + p_h;
    let j = z.to_bits() as i32;
    // Below −150 the power underflows to +0, as libm returns it; overflow (z ≥ 128) and the
    // edge at −150 are off the path.
    let underflow = j < 0 && (j & 0x7fff_ffff) > 0x4316_0000;
    let z_ok = j < 0x4300_0000 && j as u32 != 0xc316_0000;

    // 2^(p_h + p_l), with n = [z + ½] taken out of p_h where |z| > ½.
    let i = j & 0x7fff_ffff;
    let large = i > 0x3f00_0000;
    // Shift amounts kept in range where they are not used.
    let k = ((i >> 23) - 0x7f).clamp(-1, 30);
    let rounded = j.wrapping_add(0x0080_0000 >> (k + 1));
    let k = (((rounded & 0x7fff_ffff) >> 23) - 0x7f).clamp(0, 23);
    let whole = f32::from_bits(rounded as u32 & !(0x007f_ffff >> k));
    let magnitude = ((rounded & 0x007f_ffff) | 0x0080_0000) >> (23 - k);
    let signed = if j < 0 { -magnitude } else { magnitude };
    let n = if large { signed } else { 0 };
    p_h = if large { p_h - whole } else { p_h };
    let t = truncated(p_l + p_h, 0xffff_8000);
    let u = t * LG2_H;
    let v = (p_l - (t - p_h)) * LG2 + t * LG2_L;
    let z = u + v;
    let w = v - (z - u);
    let t = z * z;
    let t1 = z - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))));
    let r = (z * t1) / (t1 - 2.0) - (w + z * w);
    let z = 1.0 - (r - z);
    let j = (z.to_bits() as i32).wrapping_add(n.wrapping_shl(23));
    // A subnormal result (libm scales it) is off the path.
    let normal = (j >> 23) > 0;
    let power = if underflow {
        0.0
    } else {
        f32::from_bits(j as u32)
    };
    (power, x_ok && y_ok && z_ok && (normal || underflow))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks every lane of `x`, `y` against libm's `powf`, in groups of [`POINT_LANES`].
    fn check(pairs: &[(f32, f32)]) -> usize {
        let mut on_path = 0;
        for group in pairs.chunks(POINT_LANES) {
            let mut x = [0.5; POINT_LANES];
            let mut y = [0.5; POINT_LANES];
            for (l, &(a, b)) in group.iter().enumerate() {
                (x[l], y[l]) = (a, b);
            }
            let used = (1u32 << group.len()) - 1;
            let got = powf_lanes(&x, &y, used);
            for (l, &(a, b)) in group.iter().enumerate() {
                let want = libm::powf(a, b);
                assert_eq!(got[l].to_bits(), want.to_bits(), "powf({a:e}, {b:e})");
                on_path += usize::from(main_path(a, b).1);
            }
        }
        on_path
    }

    #[test]
    fn every_lane_is_libm_s_powf_to_the_bit() {
        let mut random = crate::geometry::test_random(0x9e37_79b9);
        // Specular cosines and exponents, where shading asks: x in [0, 1], p in [0, 2000].
        let mut shading = Vec::new();
        for _ in 0..200_000 {
            let x = random().abs();
            let p = (random().abs() * 2000.0).max(0.0);
            shading.push((x, p));
            shading.push((x * x * x, p * 0.01));
        }
        let on_path = check(&shading);
        assert!(
            on_path > shading.len() * 9 / 10,
            "{on_path} of {} on the main path",
            shading.len()
        );
        // Every interval of libm's logarithm and its rounding edges, over all positive normal
        // numbers, with tiny, negative and huge exponents (most of them overflow or underflow,
        // off the path).
        let mut grid = Vec::new();
        for bits in (0x0080_0000u32..0x7f80_0000).step_by(4093) {
            let x = f32::from_bits(bits);
            for y in [1e-7, 0.3, 1.7, 7.25, -2.5, 33.3, 1e3, 1.3e8, 1.4e8] {
                grid.push((x, y));
            }
        }
        assert!(check(&grid) > grid.len() / 4);
        // libm's own special cases, all off the path.
        let specials = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::INFINITY,
            f32::NAN,
            1e-40,
            -0.5,
            2.0,
            0.5,
        ];
        let mut special = Vec::new();
        for &a in &specials {
            for &b in &specials {
                special.extend([(a, b), (0.3, b), (a, 3.7)]);
            }
        }
        check(&special);
    }
}
