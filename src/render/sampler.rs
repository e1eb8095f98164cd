//! Where in a pixel each sample goes: a 2D Sobol (0,2)-sequence with per-pixel Owen scrambling
//! (Burley, "Practical Hash-based Owen Scrambling", JCGT 2020), seeded by the pixel alone, so an
//! image never depends on thread scheduling or tile order. One sample per pixel is the pixel's
//! center.

/// How many samples [`sample_offsets`] places at once: one AVX2 register of `u32`s.
pub const SAMPLE_LANES: usize = 8;

/// The position of sample `index` of `count` inside pixel (`x`, `y`), as offsets in [0, 1)².
#[inline(always)]
pub fn sample_offset(x: u32, y: u32, index: u32, count: u32) -> (f32, f32) {
    let (u, v) = sample_offsets(
        [x; SAMPLE_LANES],
        [y; SAMPLE_LANES],
        [index; SAMPLE_LANES],
        count,
    );
    (u[0], v[0])
}

/// [`sample_offset`] for [`SAMPLE_LANES`] samples at once, lane `l` being sample `index[l]` of
/// pixel (`x[l]`, `y[l]`): plain lane loops that the compiler turns into vector code at each
/// dispatched level, bit reversal included (a byte shuffle there, a dozen instructions a value
/// in scalar x86 code).
#[inline(always)]
pub fn sample_offsets(
    x: [u32; SAMPLE_LANES],
    y: [u32; SAMPLE_LANES],
    index: [u32; SAMPLE_LANES],
    count: u32,
) -> ([f32; SAMPLE_LANES], [f32; SAMPLE_LANES]) {
    if count <= 1 {
        return ([0.5; SAMPLE_LANES], [0.5; SAMPLE_LANES]);
    }
    let mut highest = 0;
    for &i in &index {
        highest |= i;
    }
    let mut u = [0.0; SAMPLE_LANES];
    let mut v = [0.0; SAMPLE_LANES];
    let mut seed = [0u32; SAMPLE_LANES];
    let mut second = [0u32; SAMPLE_LANES];
    for l in 0..SAMPLE_LANES {
        seed[l] = hash(x[l].wrapping_mul(0x9E37_79B9) ^ hash(y[l] ^ 0x85EB_CA6B));
    }
    sobol_dimension_2_reversed(&index, 32 - highest.leading_zeros(), &mut second);
    for l in 0..SAMPLE_LANES {
        // The scrambling works on bit-reversed values, so each dimension is generated
        // reversed and reversed once at the end.
        u[l] = to_unit(owen_scramble_reversed(
            index[l],
            hash(seed[l] ^ 0x68E3_1DA4),
        ));
        v[l] = to_unit(owen_scramble_reversed(
            second[l],
            hash(seed[l] ^ 0xB529_7A4D),
        ));
    }
    (u, v)
}

/// Maps 32 bits to [0, 1), exactly representable, never 1.
#[inline(always)]
fn to_unit(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// The second Sobol dimension of each of `index` with its bits reversed (the first, reversed,
/// is the index itself), into `out`: the generator's columns `v ^= v >> 1` from the top bit,
/// mirrored, for the low `bits` bits (every index must be below `2^bits`).
#[inline(always)]
fn sobol_dimension_2_reversed(
    index: &[u32; SAMPLE_LANES],
    bits: u32,
    out: &mut [u32; SAMPLE_LANES],
) {
    let mut column = 1u32;
    *out = [0; SAMPLE_LANES];
    for bit in 0..bits {
        for l in 0..SAMPLE_LANES {
            out[l] ^= column & 0u32.wrapping_sub(index[l] >> bit & 1);
        }
        column ^= column << 1;
    }
}

/// Nested uniform (Owen) scrambling via Laine and Karras's hash of a [0, 1) fixed-point value
/// given with its bits reversed; the result is in the usual bit order.
#[inline(always)]
fn owen_scramble_reversed(reversed: u32, seed: u32) -> u32 {
    let mut x = reversed;
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x.reverse_bits()
}

/// A 32-bit integer hash (lowbias32).
#[inline(always)]
fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_samples_are_stratified_in_4x4_and_16x1() {
        for (x, y) in [(0, 0), (17, 3), (1000, 999)] {
            let points: Vec<(f32, f32)> = (0..16).map(|i| sample_offset(x, y, i, 16)).collect();
            let mut grid = [0; 16];
            let mut rows = [0; 16];
            let mut cols = [0; 16];
            for &(u, v) in &points {
                assert!((0.0..1.0).contains(&u) && (0.0..1.0).contains(&v));
                grid[(u * 4.0) as usize * 4 + (v * 4.0) as usize] += 1;
                rows[(v * 16.0) as usize] += 1;
                cols[(u * 16.0) as usize] += 1;
            }
            assert!(grid.iter().all(|&c| c == 1), "{grid:?}");
            assert!(rows.iter().all(|&c| c == 1) && cols.iter().all(|&c| c == 1));
        }
    }

    #[test]
    fn the_second_dimension_is_the_sobol_sequence_of_its_generator_matrix() {
        // Joe and Kuo's second dimension: direction numbers m_k = 1, 3, 5, 15, 17, 51, …, i.e.
        // column k of the generator is row k of Pascal's triangle mod 2, from the top bit.
        let column = |k: u32| -> u32 {
            (0..=k)
                .filter(|&j| (0..=k).all(|b| !((j >> b) & 1 == 1 && (k >> b) & 1 == 0)))
                .map(|j| 1u32 << (31 - j))
                .fold(0, |a, b| a | b)
        };
        for index in [0u32, 1, 2, 3, 5, 12, 63, 64, 1000, 0xffff_ffff] {
            let expected = (0..32)
                .filter(|&k| index >> k & 1 == 1)
                .map(column)
                .fold(0, |a, b| a ^ b);
            let mut out = [0; SAMPLE_LANES];
            sobol_dimension_2_reversed(&[index; SAMPLE_LANES], 32, &mut out);
            assert_eq!(out[0].reverse_bits(), expected, "{index}");
        }
    }

    #[test]
    fn each_lane_is_placed_as_if_alone_whatever_the_other_lanes_hold() {
        // The Sobol loop runs to the highest index among the lanes: a lane with a small index
        // beside large ones must still get its own position.
        let x = [0, 5, 5, 1919, 7, 0, 3, 640];
        let y = [0, 5, 6, 1079, 7, 1, 3, 2];
        let index = [0, 1, 63, 2, 1000, 5, 12, 0xffff_fffe];
        let (u, v) = sample_offsets(x, y, index, 64);
        for l in 0..SAMPLE_LANES {
            assert_eq!(
                (u[l], v[l]),
                sample_offset(x[l], y[l], index[l], 64),
                "lane {l}"
            );
        }
    }

    #[test]
    fn pixels_get_different_patterns_and_one_sample_is_the_center() {
        assert_ne!(sample_offset(0, 0, 0, 4), sample_offset(1, 0, 0, 4));
        assert_eq!(sample_offset(5, 5, 0, 1), (0.5, 0.5));
    }
}
