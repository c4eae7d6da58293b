//! Deterministic per-pixel random numbers.
//!
//! Every number is a pure function of (seed, pixel, sample index, dimension): a hash, not a
//! stream. So the image never depends on which thread renders which tile, nor in which order.
//! The hash is SplitMix64's finaliser (Steele, Lea and Flood, "Fast splittable pseudorandom
//! number generators", OOPSLA 2014) applied to a combination of the inputs.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};

/// SplitMix64 finaliser: a bijective 64-bit mixer with full avalanche.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The random numbers of one camera sample of one pixel.
#[derive(Clone, Debug)]
pub struct Sampler {
    /// (seed, pixel, sample), mixed into `key` at the first draw: the debug integrators
    /// draw nothing, and the three mixes were 2 % of a depth render's instructions.
    inputs: [u64; 3],
    key: Option<u64>,
    dimension: u64,
}

impl Sampler {
    /// The sequence of sample `sample` of pixel (x, y) for a given seed.
    pub fn new(x: u32, y: u32, sample: u32, seed: u64) -> Self {
        let pixel = (u64::from(y) << 32) | u64::from(x);
        Self {
            inputs: [seed, pixel, u64::from(sample)],
            key: None,
            dimension: 0,
        }
    }

    /// The next number in [0, 1), with 53 random bits.
    pub fn next_1d(&mut self) -> f64 {
        let [seed, pixel, sample] = self.inputs;
        let key = *self.key.get_or_insert_with(|| {
            mix64(mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15) ^ pixel) ^ sample)
        });
        let bits = mix64(key ^ mix64(self.dimension.wrapping_add(0x632b_e59b_d9b4_e019)));
        self.dimension += 1;
        (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Two numbers in [0, 1)².
    pub fn next_2d(&mut self) -> DVec2 {
        let a = self.next_1d();
        DVec2::new(a, self.next_1d())
    }
}

/// The `index`-th point of Roberts' R₂ sequence (Martin Roberts, "The unreasonable
/// effectiveness of quasirandom sequences", 2018), rotated toroidally by `shift`: a
/// low-discrepancy set of pixel offsets for anti-aliasing.
pub fn r2_point(index: u32, shift: DVec2) -> DVec2 {
    // 1/φ₂ and 1/φ₂², with φ₂ the plastic number (the real root of x³ = x + 1).
    const A1: f64 = 0.754_877_666_246_692_8;
    const A2: f64 = 0.569_840_290_998_053_2;
    let p = DVec2::new(
        shift.x + A1 * f64::from(index),
        shift.y + A2 * f64::from(index),
    );
    p - p.floor()
}

/// A direction on the hemisphere around +Z with density cos θ / π (Malley's method).
pub fn cosine_hemisphere(u: DVec2) -> DVec3 {
    let r = u.x.sqrt();
    let phi = 2.0 * PI * u.y;
    DVec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u.x).max(0.0).sqrt())
}

/// A direction in the cone around +Z with half-angle θmax, uniform in solid angle.
pub fn uniform_cone(u: DVec2, cos_theta_max: f64) -> DVec3 {
    let cos_theta = 1.0 - u.x * (1.0 - cos_theta_max);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    DVec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta)
}

/// An orthonormal basis (t, b, n) around the unit vector `n` (Duff et al., "Building an
/// orthonormal basis, revisited", JCGT 2017).
pub fn frame(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// `local` (in the frame whose z axis is `n`) in world coordinates.
pub fn to_world(local: DVec3, n: DVec3) -> DVec3 {
    let (t, b) = frame(n);
    local.x * t + local.y * b + local.z * n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_depend_only_on_their_inputs() {
        let mut a = Sampler::new(3, 4, 5, 6);
        let mut b = Sampler::new(3, 4, 5, 6);
        let xs: Vec<f64> = (0..8).map(|_| a.next_1d()).collect();
        let ys: Vec<f64> = (0..8).map(|_| b.next_1d()).collect();
        assert_eq!(xs, ys);
        let mut c = Sampler::new(4, 3, 5, 6);
        assert_ne!(xs[0], c.next_1d());
    }

    #[test]
    fn numbers_are_uniform_in_unit_interval() {
        let mut s = Sampler::new(1, 2, 3, 4);
        let n = 100_000;
        let mut buckets = [0u32; 10];
        for _ in 0..n {
            let x = s.next_1d();
            assert!((0.0..1.0).contains(&x));
            buckets[(x * 10.0) as usize] += 1;
        }
        // Binomial standard deviation √(n·0.1·0.9) ≈ 95: 6σ bounds.
        for b in buckets {
            assert!((b as i64 - 10_000).abs() < 600, "{buckets:?}");
        }
    }

    #[test]
    fn frame_is_orthonormal() {
        for n in [DVec3::Z, -DVec3::Z, DVec3::new(1.0, 2.0, -3.0).normalize()] {
            let (t, b) = frame(n);
            assert!(t.dot(b).abs() < 1e-12 && t.dot(n).abs() < 1e-12 && b.dot(n).abs() < 1e-12);
            assert!((t.length() - 1.0).abs() < 1e-12 && (b.length() - 1.0).abs() < 1e-12);
            assert!((t.cross(b) - n).length() < 1e-12);
        }
    }
}
