//! A ray in a frame aligned with it, shared by the exact methods.

use glam::DVec3;

use crate::Ray;

/// A ray expressed in a frame aligned with it: the two planes through the ray (unit normals
/// `n1`, `n2`, orthogonal to each other and to the direction) and the projection onto the
/// direction. Built once per ray and shared by every patch the ray is tested against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayFrame {
    /// The ray's origin `o`.
    pub origin: DVec3,
    /// The ray's direction as given (not normalised).
    pub dir: DVec3,
    /// ‖dir‖.
    pub dir_length: f64,
    /// `dir / ‖dir‖²`, so that `t = t_axis·(p − o)`.
    pub t_axis: DVec3,
    /// Unit normal of the first plane through the ray, orthogonal to `dir`.
    pub n1: DVec3,
    /// Unit normal of the second plane through the ray, orthogonal to `dir` and `n1`
    /// (`n1`, `n2`, `dir / ‖dir‖` are right-handed).
    pub n2: DVec3,
    /// Start of the ray's interval, in units of ‖dir‖ (as in [`Ray`]).
    pub t_min: f64,
    /// End of the ray's interval, in units of ‖dir‖ (may be +∞).
    pub t_max: f64,
    /// max(|oₓ|, |o_y|, |o_z|), used in the rounding bound of the residual.
    pub origin_magnitude: f64,
}

impl RayFrame {
    /// The frame of `ray`; `None` for rays that cannot be traced (see [`Ray::is_valid`]).
    // Inlined, so that the frame is built where the search keeps it (returned from a call,
    // it was copied there by `memcpy`, ~30 instructions a ray).
    #[inline]
    pub fn new(ray: &Ray) -> Option<Self> {
        if !ray.is_valid() {
            return None;
        }
        let len2 = ray.dir.length_squared();
        if !len2.is_normal() {
            // Subnormal or overflowing ‖d‖²: no reliable frame. (A normal ‖d‖² also makes
            // d/‖d‖ finite: every |dᵢ| ≤ ‖d‖.)
            return None;
        }
        let dir_length = len2.sqrt();
        let unit = ray.dir / dir_length;
        let (n1, n2) = orthonormal_basis(unit);
        Some(Self {
            origin: ray.origin,
            dir: ray.dir,
            dir_length,
            t_axis: ray.dir / len2,
            n1,
            n2,
            t_min: ray.t_min,
            t_max: ray.t_max,
            origin_magnitude: ray.origin.abs().max_element(),
        })
    }

    /// The same frame with the interval's end replaced.
    pub fn with_t_max(self, t_max: f64) -> Self {
        Self { t_max, ..self }
    }

    /// The same frame with the interval's start replaced.
    pub fn with_t_min(self, t_min: f64) -> Self {
        Self { t_min, ..self }
    }

    /// (distance to plane 1, distance to plane 2, t) of a point.
    #[inline]
    pub fn project(&self, p: DVec3) -> DVec3 {
        let w = p - self.origin;
        DVec3::new(self.n1.dot(w), self.n2.dot(w), self.t_axis.dot(w))
    }
}

/// Two unit vectors completing the unit vector `n` to a right-handed orthonormal basis,
/// branch-free (Duff, Burgess, Christensen, Hery, Kensler, Liani, Villemin, "Building an
/// Orthonormal Basis, Revisited", JCGT 2017).
fn orthonormal_basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_orthonormal() {
        for d in [
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
            DVec3::new(0.3, -0.4, 0.5).normalize(),
        ] {
            let (a, b) = orthonormal_basis(d);
            assert!((a.length() - 1.0).abs() < 1e-15 && (b.length() - 1.0).abs() < 1e-15);
            assert!(a.dot(b).abs() < 1e-15 && a.dot(d).abs() < 1e-15 && b.dot(d).abs() < 1e-15);
            assert!((a.cross(b) - d).length() < 1e-15);
        }
    }
    #[test]
    fn invalid_rays_have_no_frame() {
        let o = DVec3::ZERO;
        assert!(RayFrame::new(&Ray::new(o, DVec3::ZERO)).is_none());
        assert!(RayFrame::new(&Ray::new(o, DVec3::NAN)).is_none());
        assert!(RayFrame::new(&Ray::new(o, DVec3::new(f64::INFINITY, 0.0, 0.0))).is_none());
        assert!(RayFrame::new(&Ray::new(DVec3::NAN, DVec3::Z)).is_none());
    }
}
