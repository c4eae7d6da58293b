//! Spline mathematics and exact ray–patch intersection for patchtrace.
//!
//! Bézier curves and patches of any degree, the classic spline bases and their matrices,
//! parameterisation of point sequences, the `.bpt` model format, and three ways to
//! intersect a ray with a patch.

mod basis;
mod bernstein;
mod bounds;
mod bpt;
mod curve;
mod ffd;
pub mod intersect;
mod lanes;
mod parameterization;
mod patch;
pub mod taylor;
mod tessellate;
pub mod test_util;
mod topology;

pub use basis::{
    BEZIER_MATRIX, CATMULL_ROM_MATRIX, CatmullRom, CubicHermite, HERMITE_MATRIX, Lagrange,
    LinearSpline, barry_goldman, bezier_matrix, bezier_to_monomial, eval_cubic_basis,
    monomial_to_bezier,
};
pub use bernstein::{
    bernstein, bernstein_all, bernstein_all_into, bernstein_product, bernstein_product_2d,
    bernstein_recursive, binomial,
};
pub use bounds::Aabb;
pub use bpt::{
    BptError, BptErrorKind, BptLocation, MAX_BPT_BYTES, MAX_PATCHES, parse_bpt, read_bpt, write_bpt,
};
pub use curve::{
    BezierCurve, ControlPoint, control_bounds, de_casteljau, de_casteljau_with_derivative,
    de_casteljau_with_second_derivative, elevate_curve, hodograph, split_curve, subsegment_curve,
};
pub use ffd::{Axis, BezierVolume, deviation_bound, max_deviation};
pub use intersect::clipping::ClippingIntersector;
pub use intersect::subdivision::SubdivisionIntersector;
pub use intersect::tessellation::TessellatedIntersector;
pub use intersect::triangle::{TriangleHit, WatertightRay, intersect_triangle};
pub use intersect::{DEFAULT_TOLERANCE, LeavingPoint, PatchHit, PatchIntersector, Ray, Work};
pub use parameterization::Parameterization;
pub use patch::{BezierPatch, MAX_DEGREE, MAX_SUBDIVISION_DEPTH, PatchDerivatives, PatchPoint};
pub use tessellate::{MAX_TESSELLATION_SEGMENTS, Mesh, tessellate_adaptive, tessellate_uniform};
pub use topology::{
    Boundary, DEFAULT_WELD_TOLERANCE, DegenerateEdge, PatchEdge, SharedEdge, Topology,
};

/// Whether every coordinate of `vectors` is finite: 0·x is ±0 for finite x and NaN for ±∞
/// and NaN, so the sum of the products is 0 exactly when all are. Float arithmetic and one
/// compare, instead of glam's integer bit test per coordinate (`Ray::is_valid` and the
/// renderer's sample test: 3–4 instructions per camera ray each).
#[inline]
pub fn all_finite<const N: usize>(vectors: [glam::DVec3; N]) -> bool {
    let Some((first, rest)) = vectors.split_first() else {
        return true;
    };
    let zeros = rest.iter().fold(*first * 0.0, |sum, v| sum + *v * 0.0);
    zeros.x + zeros.y + zeros.z == 0.0
}

/// γₙ = nε / (1 − nε) with ε = 2⁻⁵³, the bound on the relative error of n successive
/// rounded f64 operations (Higham; Pharr et al., PBR 4th ed., §6.8.1).
#[inline]
pub fn gamma(n: u32) -> f64 {
    let e = f64::EPSILON * 0.5;
    (n as f64 * e) / (1.0 - n as f64 * e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// `all_finite` agrees with glam's `is_finite` for every combination of zeros, extreme
    /// finite values, subnormals, infinities and NaN, alone and beside a second vector.
    #[test]
    fn all_finite_matches_glam() {
        let values = [
            0.0,
            -0.0,
            1.0,
            f64::MAX,
            f64::MIN,
            f64::from_bits(1),
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for x in values {
            for y in values {
                for z in values {
                    let v = DVec3::new(x, y, z);
                    assert_eq!(all_finite([v]), v.is_finite(), "{v:?}");
                    for w in values.map(DVec3::splat) {
                        let both = v.is_finite() && w.is_finite();
                        assert_eq!(all_finite([v, w]), both, "{v:?}, {w:?}");
                    }
                }
            }
        }
    }
}
