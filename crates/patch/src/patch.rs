//! Tensor-product Bézier patches of any degree m × n.
//!
//! A patch of degree `m` in u and `n` in v has (n+1) *lines* of (m+1) control points
//! `P[i][j]` (line `i`, position `j` along the line), and
//!
//! ```text
//! S(u, v) = Σᵢ₌₀ⁿ Σⱼ₌₀ᵐ Bᵢⁿ(v) Bⱼᵐ(u) P[i][j]
//! ```
//!
//! so u runs along a line and v across the lines — the `.bpt` layout.

use std::ops::{Mul, Sub};

use glam::{DAffine3, DVec3};

use crate::basis::bezier_to_monomial;
use crate::curve::{de_casteljau_with_second_derivative, elevate_curve, subsegment_curve};
use crate::lanes::F64x2;
use crate::taylor::TaylorBicubic;
use crate::{Aabb, binomial};
// The curve routines live in `curve.rs`; re-exported here for existing `crate::patch::` paths.
pub(crate) use crate::curve::{de_casteljau, de_casteljau_with_derivative, split_curve};

/// The largest degree in either direction that this crate accepts. De Casteljau works on
/// stack buffers of `MAX_DEGREE + 1` points. 63 leaves room for exact free-form deformation of
/// bicubic patches (degree 3(l+m+n)) by volumes of degree up to 7 in each direction.
pub const MAX_DEGREE: usize = 63;

/// The deepest subdivision (halvings per direction) that
/// [`BezierPatch::subdivision_depth`] returns: 4⁻³² ≈ 5e-20 shrinks any bound below f64
/// resolution relative to the patch, so deeper splits cannot help.
pub const MAX_SUBDIVISION_DEPTH: u32 = 32;

/// A value counts as signal, not rounding noise, when it exceeds this multiple of its
/// running error bound (margin for the bounds' own first-order approximations).
const NOISE_FACTOR: f64 = 4.0;

/// Bound on ‖â × b̂ − a × b‖ for computed vectors of norms `la`, `lb` with errors `ea`, `eb`,
/// plus the rounding of the cross product itself and of `sums` further additions
/// (each component is two products and a difference: γ₃ per term, ≤ 2 terms of ≤ la·lb).
fn cross_error(la: f64, ea: f64, lb: f64, eb: f64, sums: usize) -> f64 {
    la * eb + ea * lb + ea * eb + 2.0 * crate::gamma(3 + sums as u32) * la * lb
}

/// A tensor-product Bézier patch, control points stored line by line (v-major).
#[derive(Clone, Debug, PartialEq)]
pub struct BezierPatch {
    degree_u: usize,
    degree_v: usize,
    points: Vec<DVec3>,
    /// A bicubic patch's Taylor form, which [`Self::eval_derivatives`] evaluates (derived
    /// from `points`, so equal patches have equal forms).
    taylor: Option<Box<TaylorBicubic>>,
}

/// Value and first partial derivatives of a patch at one (u, v).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchPoint {
    pub point: DVec3,
    pub du: DVec3,
    pub dv: DVec3,
}

/// Value, first and second partial derivatives of a patch at one (u, v).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PatchDerivatives {
    pub point: DVec3,
    pub du: DVec3,
    pub dv: DVec3,
    /// ∂²S/∂u².
    pub duu: DVec3,
    /// ∂²S/∂u∂v.
    pub duv: DVec3,
    /// ∂²S/∂v².
    pub dvv: DVec3,
}

impl BezierPatch {
    /// A patch of degree `degree_u × degree_v` from `(degree_v + 1)` lines of
    /// `(degree_u + 1)` points.
    ///
    /// # Panics
    /// If `points.len() != (degree_u + 1)(degree_v + 1)` or a degree exceeds [`MAX_DEGREE`].
    /// Parsers check both before calling.
    pub fn new(degree_u: usize, degree_v: usize, points: Vec<DVec3>) -> Self {
        assert!(
            degree_u <= MAX_DEGREE && degree_v <= MAX_DEGREE,
            "degree too high"
        );
        assert_eq!(
            points.len(),
            (degree_u + 1) * (degree_v + 1),
            "wrong point count"
        );
        let taylor = points
            .first_chunk::<16>()
            .filter(|_| degree_u == 3 && degree_v == 3)
            .map(|net| Box::new(TaylorBicubic::new(net)));
        Self {
            degree_u,
            degree_v,
            points,
            taylor,
        }
    }

    /// The bytes this patch holds on the heap: its control points and, for a bicubic patch,
    /// its Taylor form.
    pub fn heap_bytes(&self) -> usize {
        std::mem::size_of_val(self.points.as_slice())
            + self
                .taylor
                .as_ref()
                .map_or(0, |_| std::mem::size_of::<TaylorBicubic>())
    }

    /// Builds a patch from a function of the line `i` and position `j`.
    pub fn from_fn(degree_u: usize, degree_v: usize, f: impl Fn(usize, usize) -> DVec3) -> Self {
        let points = (0..=degree_v)
            .flat_map(|i| (0..=degree_u).map(move |j| (i, j)))
            .map(|(i, j)| f(i, j))
            .collect();
        Self::new(degree_u, degree_v, points)
    }

    pub fn degree_u(&self) -> usize {
        self.degree_u
    }

    pub fn degree_v(&self) -> usize {
        self.degree_v
    }

    /// All control points, line by line: `points()[i * (degree_u + 1) + j] = P[i][j]`.
    pub fn points(&self) -> &[DVec3] {
        &self.points
    }

    /// Control point `P[i][j]`: line `i` (v direction), position `j` (u direction).
    pub fn point(&self, i: usize, j: usize) -> DVec3 {
        self.points[i * (self.degree_u + 1) + j]
    }

    /// Line `i` of the control net (a Bézier curve in u at v = i/n of the net).
    pub fn line(&self, i: usize) -> &[DVec3] {
        let w = self.degree_u + 1;
        &self.points[i * w..(i + 1) * w]
    }

    /// S(u, v), by de Casteljau along every line (in u) and then across them (in v).
    ///
    /// Error ≤ γ₃₍ₘ₊ₙ₎ · maxᵢⱼ ‖Pᵢⱼ‖ per coordinate for (u, v) ∈ [0, 1]² (the bound of
    /// [`crate::de_casteljau`] applied twice; the intermediate points stay in the convex hull).
    pub fn eval(&self, u: f64, v: f64) -> DVec3 {
        let mut across = [DVec3::ZERO; MAX_DEGREE + 1];
        for i in 0..=self.degree_v {
            across[i] = de_casteljau(self.line(i), u);
        }
        de_casteljau(&across[..=self.degree_v], v)
    }

    /// S(u, v) evaluated in the other order: down every column (in v), then across them (in u).
    /// The same polynomial, so it agrees with [`BezierPatch::eval`] within the same bound.
    pub fn eval_vu(&self, u: f64, v: f64) -> DVec3 {
        let mut across = [DVec3::ZERO; MAX_DEGREE + 1];
        let mut column = [DVec3::ZERO; MAX_DEGREE + 1];
        for j in 0..=self.degree_u {
            self.column_into(j, &mut column);
            across[j] = de_casteljau(&column[..=self.degree_v], v);
        }
        de_casteljau(&across[..=self.degree_u], u)
    }

    /// S(u, v) with ∂S/∂u and ∂S/∂v.
    ///
    /// Bicubic patches (the tea set) are evaluated in their Taylor form
    /// ([`crate::taylor::TaylorBicubic`], within its own bounds). Other patches of degree ≤ 3
    /// in both directions (the renderer's bilinear ground) are summed in the explicit
    /// Bernstein basis ([`Self::low_degree_sums`]), several times faster than de Casteljau,
    /// which handles every other degree. Both stay within the bounds of
    /// `first_derivative_error` and of [`Self::eval_error`]: a basis value
    /// Bⱼⁿ or dBⱼⁿ/du (n ≤ 3) carries ≤ 5 roundings, a product of two ≤ 11, and the
    /// (m + 1)(n + 1)-term sum adds (m + 1)(n + 1) − 1, against the 3(m + n) + 2 levels of
    /// de Casteljau, on the same Σ|dBⱼⁿ| ≤ 2n scale.
    #[inline(always)]
    pub fn eval_derivatives(&self, u: f64, v: f64) -> PatchPoint {
        if self.degree_u == 3 && self.degree_v == 3 {
            return self.eval_derivatives_bicubic(u, v);
        }
        if self.degree_u <= 3 && self.degree_v <= 3 {
            return self.eval_derivatives_low_degree(u, v);
        }
        self.eval_derivatives_de_casteljau(u, v)
    }

    /// [`Self::eval_derivatives`] of degrees ≤ 3 other than bicubic: [`Self::low_degree_sums`]
    /// without the second derivatives. Not inlined, so that the bicubic case, which Newton
    /// inlines, stays as small as before.
    #[inline(never)]
    fn eval_derivatives_low_degree(&self, u: f64, v: f64) -> PatchPoint {
        let d = self.low_degree_sums::<false>(u, v);
        PatchPoint {
            point: d.point,
            du: d.du,
            dv: d.dv,
        }
    }

    /// S, Sᵤ, Sᵥ and, with `SECOND`, Sᵤᵤ, Sᵤᵥ, Sᵥᵥ of a patch of degree ≤ 3 in u and in v
    /// ([`Self::bernstein_sums`] for its degrees; zero for higher degrees, which callers send
    /// to de Casteljau).
    fn low_degree_sums<const SECOND: bool>(&self, u: f64, v: f64) -> PatchDerivatives {
        // One fully unrolled sum per degree pair: with the degrees known only at run time,
        // the loops cost 251 instructions per bilinear evaluation (the renderer's ground).
        match (self.degree_u, self.degree_v) {
            (0, 0) => self.bernstein_sums::<0, 0, SECOND>(u, v),
            (0, 1) => self.bernstein_sums::<0, 1, SECOND>(u, v),
            (0, 2) => self.bernstein_sums::<0, 2, SECOND>(u, v),
            (0, 3) => self.bernstein_sums::<0, 3, SECOND>(u, v),
            (1, 0) => self.bernstein_sums::<1, 0, SECOND>(u, v),
            (1, 1) => self.bernstein_sums::<1, 1, SECOND>(u, v),
            (1, 2) => self.bernstein_sums::<1, 2, SECOND>(u, v),
            (1, 3) => self.bernstein_sums::<1, 3, SECOND>(u, v),
            (2, 0) => self.bernstein_sums::<2, 0, SECOND>(u, v),
            (2, 1) => self.bernstein_sums::<2, 1, SECOND>(u, v),
            (2, 2) => self.bernstein_sums::<2, 2, SECOND>(u, v),
            (2, 3) => self.bernstein_sums::<2, 3, SECOND>(u, v),
            (3, 0) => self.bernstein_sums::<3, 0, SECOND>(u, v),
            (3, 1) => self.bernstein_sums::<3, 1, SECOND>(u, v),
            (3, 2) => self.bernstein_sums::<3, 2, SECOND>(u, v),
            (3, 3) => self.bernstein_sums::<3, 3, SECOND>(u, v),
            _ => PatchDerivatives::default(),
        }
    }

    /// S, Sᵤ, Sᵥ and, with `SECOND`, Sᵤᵤ, Sᵤᵥ, Sᵥᵥ of this patch, of degree `M × N` (≤ 3
    /// each), as S = Σᵢ Bᵢᴺ(v) Σⱼ Bⱼᴹ(u) P[i][j] with every line's sum taken left to right
    /// (zero if the patch has another number of points). For a bicubic patch these are the
    /// operations of [`Self::bicubic_sums`], which gives the same results bit for bit.
    #[inline(always)]
    fn bernstein_sums<const M: usize, const N: usize, const SECOND: bool>(
        &self,
        u: f64,
        v: f64,
    ) -> PatchDerivatives {
        let mut d = PatchDerivatives::default();
        if self.points.len() != (M + 1) * (N + 1) {
            return d;
        }
        let (bu, du, d2u) = low_degree_basis(M, u);
        let (bv, dv, d2v) = low_degree_basis(N, v);
        for (i, line) in self.points.chunks_exact(M + 1).enumerate() {
            let sum = |w: [f64; 4]| {
                let mut total = w[0] * line[0];
                for j in 1..=M {
                    total += w[j] * line[j];
                }
                total
            };
            let (value, slope) = (sum(bu), sum(du));
            d.point += bv[i] * value;
            d.dv += dv[i] * value;
            d.du += bv[i] * slope;
            if SECOND {
                d.duu += bv[i] * sum(d2u);
                d.duv += dv[i] * slope;
                d.dvv += d2v[i] * value;
            }
        }
        d
    }

    /// The bicubic case of [`Self::eval_derivatives`]: the Taylor form (callgrind, render
    /// loop of the 1024×768 bench view: subdivision 1 334 → 1 219 instructions per camera
    /// ray, clipping 1 358 → 1 260), or beyond its reach [`Self::bicubic_sums`] without the
    /// second derivatives.
    #[inline(never)]
    fn eval_derivatives_bicubic(&self, u: f64, v: f64) -> PatchPoint {
        if let Some(d) = self
            .taylor
            .as_ref()
            .and_then(|taylor| taylor.eval_derivatives(u, v))
        {
            return d;
        }
        let Some(d) = self.bicubic_sums::<false>(u, v) else {
            // Unreachable: a bicubic patch has 16 points.
            return self.eval_derivatives_de_casteljau(u, v);
        };
        PatchPoint {
            point: d.point,
            du: d.du,
            dv: d.dv,
        }
    }

    /// S, Sᵤ, Sᵥ and, with `SECOND`, Sᵤᵤ, Sᵤᵥ, Sᵥᵥ of a bicubic patch (`None` for any other
    /// number of points; the second derivatives are zero without `SECOND`). The x and y
    /// coordinates are summed in the two lanes of an [`F64x2`], then the z coordinates with a
    /// line's (value.z, slope.z) together in another, each lane with the operations, in the
    /// order, of the scalar sum S = Σᵢ Bᵢ³(v) Σⱼ Bⱼ³(u) P[i][j] (so the results are that
    /// sum's, bit for bit, and the first derivatives the same with or without `SECOND`).
    #[inline(always)]
    fn bicubic_sums<const SECOND: bool>(&self, u: f64, v: f64) -> Option<PatchDerivatives> {
        let p = self.points.first_chunk::<16>()?;
        // The bases in u (low lanes) and v (high lanes) at once, then splat over both lanes.
        let (b, d) = cubic_basis(F64x2::new(u, v));
        let d2 = cubic_second_derivative_basis(F64x2::new(u, v));
        let (bu, du, d2u) = (
            b.map(F64x2::splat_lo),
            d.map(F64x2::splat_lo),
            d2.map(F64x2::splat_lo),
        );
        let (bv, dv, d2v) = (
            b.map(F64x2::splat_hi),
            d.map(F64x2::splat_hi),
            d2.map(F64x2::splat_hi),
        );
        // (Bⱼ³(u), dBⱼ³/du): the weights of a line's (value.z, slope.z).
        let bdu: [F64x2; 4] = std::array::from_fn(|j| b[j].zip_lo(d[j]));
        let zero = F64x2::splat(0.0);
        let (lines, _) = p.as_chunks::<4>();
        // x and y first, then z: 310 instructions per evaluation of S, Sᵤ, Sᵥ, against 317
        // in one pass (fewer registers spilled).
        let (mut point_xy, mut du_xy, mut dv_xy) = (zero, zero, zero);
        let (mut duu_xy, mut duv_xy, mut dvv_xy) = (zero, zero, zero);
        for (i, line) in lines.iter().enumerate() {
            let xy = |j: usize| F64x2::xy(line[j]);
            let sum = |w: [F64x2; 4]| w[0] * xy(0) + w[1] * xy(1) + w[2] * xy(2) + w[3] * xy(3);
            let (value, slope) = (sum(bu), sum(du));
            point_xy = point_xy + bv[i] * value;
            dv_xy = dv_xy + dv[i] * value;
            du_xy = du_xy + bv[i] * slope;
            if SECOND {
                duu_xy = duu_xy + bv[i] * sum(d2u);
                duv_xy = duv_xy + dv[i] * slope;
                dvv_xy = dvv_xy + d2v[i] * value;
            }
        }
        // (S.z, Sᵤ.z) and (Sᵥ.z, Sᵤᵥ.z); Sᵤᵤ.z and Sᵥᵥ.z in low lanes.
        let (mut point_du_z, mut dv_duv_z, mut duu_z, mut dvv_z) = (zero, zero, zero, zero);
        for (i, line) in lines.iter().enumerate() {
            let z = |j: usize| F64x2::splat(line[j].z);
            let sum = |w: [F64x2; 4]| w[0] * z(0) + w[1] * z(1) + w[2] * z(2) + w[3] * z(3);
            let value_slope = sum(bdu);
            point_du_z = point_du_z + bv[i] * value_slope;
            dv_duv_z = dv_duv_z + dv[i] * value_slope;
            if SECOND {
                duu_z = duu_z.add_lo(bv[i].mul_lo(sum(d2u)));
                dvv_z = dvv_z.add_lo(d2v[i].mul_lo(value_slope));
            }
        }
        let vector = |xy: F64x2, z: f64| DVec3::new(xy.lo(), xy.hi(), z);
        Some(PatchDerivatives {
            point: vector(point_xy, point_du_z.lo()),
            du: vector(du_xy, point_du_z.hi()),
            dv: vector(dv_xy, dv_duv_z.lo()),
            duu: vector(duu_xy, duu_z.lo()),
            duv: vector(duv_xy, dv_duv_z.hi()),
            dvv: vector(dvv_xy, dvv_z.lo()),
        })
    }

    /// [`Self::eval_derivatives`] by de Casteljau, for any degree.
    pub fn eval_derivatives_de_casteljau(&self, u: f64, v: f64) -> PatchPoint {
        let mut value = [DVec3::ZERO; MAX_DEGREE + 1];
        let mut slope = [DVec3::ZERO; MAX_DEGREE + 1];
        for i in 0..=self.degree_v {
            (value[i], slope[i]) = de_casteljau_with_derivative(self.line(i), u);
        }
        let (point, dv) = de_casteljau_with_derivative(&value[..=self.degree_v], v);
        let du = de_casteljau(&slope[..=self.degree_v], v);
        PatchPoint { point, du, dv }
    }

    /// S(u, v) with its first and second partial derivatives.
    ///
    /// Bicubic patches are summed in the explicit Bernstein basis, as by
    /// [`Self::eval_derivatives`] (whose S, ∂S/∂u and ∂S/∂v this returns bit for bit); the
    /// second-derivative weights d²Bⱼ³/dt² = 6(Bⱼ₋₂¹ − 2Bⱼ₋₁¹ + Bⱼ¹) carry ≤ 3 roundings, on the
    /// Σ|d²Bⱼ³| ≤ 4m(m − 1) scale of de Casteljau's second differences.
    pub fn eval_second_derivatives(&self, u: f64, v: f64) -> PatchDerivatives {
        if self.degree_u == 3 && self.degree_v == 3 {
            return self.eval_second_derivatives_bicubic(u, v);
        }
        if self.degree_u <= 3 && self.degree_v <= 3 {
            return self.low_degree_sums::<true>(u, v);
        }
        self.eval_second_derivatives_de_casteljau(u, v)
    }

    /// The bicubic case of [`Self::eval_second_derivatives`]: [`Self::bicubic_sums`].
    #[inline]
    fn eval_second_derivatives_bicubic(&self, u: f64, v: f64) -> PatchDerivatives {
        self.bicubic_sums::<true>(u, v).unwrap_or_else(|| {
            // Unreachable: a bicubic patch has 16 points.
            self.eval_second_derivatives_de_casteljau(u, v)
        })
    }

    /// [`Self::eval_second_derivatives`] by de Casteljau, for any degree.
    pub fn eval_second_derivatives_de_casteljau(&self, u: f64, v: f64) -> PatchDerivatives {
        let n = self.degree_v;
        let mut value = [DVec3::ZERO; MAX_DEGREE + 1];
        let mut slope = [DVec3::ZERO; MAX_DEGREE + 1];
        let mut curvature = [DVec3::ZERO; MAX_DEGREE + 1];
        for i in 0..=n {
            (value[i], slope[i], curvature[i]) =
                de_casteljau_with_second_derivative(self.line(i), u);
        }
        let (point, dv, dvv) = de_casteljau_with_second_derivative(&value[..=n], v);
        let (du, duv) = de_casteljau_with_derivative(&slope[..=n], v);
        let duu = de_casteljau(&curvature[..=n], v);
        PatchDerivatives {
            point,
            du,
            dv,
            duu,
            duv,
            dvv,
        }
    }

    /// The unit normal in the direction of ∂S/∂u × ∂S/∂v; finite for every finite patch.
    ///
    /// Where the cross product vanishes — a boundary line collapsed to one point, as at the
    /// teapot's lid knob and bottom — the normal is the exact limit from the interior. At a
    /// collapsed line v = 0, ∂S/∂u = v·∂²S/∂u∂v + O(v²), so the limit direction is
    /// ∂²S/∂u∂v × ∂S/∂v (and −∂²S/∂u∂v × ∂S/∂v at v = 1, where v − 1 < 0). In general the
    /// normal N(s) = Sᵤ × Sᵥ along the segment from (u, v) into the patch (towards the far
    /// corner) is a polynomial Σ Nᵣ sʳ, and the limit s → 0⁺ points along the first Nᵣ that
    /// is not rounding noise; this covers collapsed lines, their corners and other isolated
    /// singular points. "Noise" means below 4× a running bound on the rounding error of the
    /// computed value (γ-bounds from the control-point magnitudes; 4 leaves margin for the
    /// bound's own approximations), so near a pole the direct cross product is used as long
    /// as it carries information. A patch without any tangent plane (all points collinear)
    /// falls back to the cross product of the control net's diagonals, and to +Z if even that
    /// vanishes. Never NaN.
    pub fn normal(&self, u: f64, v: f64) -> DVec3 {
        let d = self.eval_derivatives(u, v);
        let n = d.du.cross(d.dv);
        let (e_du, e_dv) = self.first_derivative_error();
        let err = cross_error(d.du.length(), e_du, d.dv.length(), e_dv, 0);
        let len = n.length();
        if len.is_finite() && len > NOISE_FACTOR * err {
            return n / len;
        }
        self.limit_normal(u, v)
            .or_else(|| self.net_normal())
            .unwrap_or(DVec3::Z)
    }

    /// max ‖P[i][j]‖, the scale of rounding errors in evaluating the patch.
    fn max_point_norm(&self) -> f64 {
        // One square root, not one per point: normal() calls this per hit.
        self.points
            .iter()
            .map(|p| p.length_squared())
            .fold(0.0, f64::max)
            .sqrt()
    }

    /// Bounds on the rounding error (Euclidean norm) of ∂S/∂u and ∂S/∂v as computed by
    /// [`BezierPatch::eval_derivatives`] for (u, v) ∈ [0, 1]²: the values entering the last
    /// difference carry ≤ γ₃₍ₘ₊ₙ₎ M (M = max‖P‖), the difference of two doubles it and the
    /// factor m (or n) scales it; √3 converts per-coordinate bounds to the norm.
    fn first_derivative_error(&self) -> (f64, f64) {
        let g = crate::gamma(3 * (self.degree_u + self.degree_v) as u32 + 2);
        let scale = 2.0 * g * self.max_point_norm() * 3f64.sqrt();
        let sums = (self.degree_u as f64 * scale, self.degree_v as f64 * scale);
        if self.taylor.is_some() {
            // Per coordinate, for coordinates of magnitude ≤ max‖P‖; √3 for the norm.
            let e = crate::taylor::derivative_error(self.max_point_norm()) * 3f64.sqrt();
            return (sums.0.max(e), sums.1.max(e));
        }
        sums
    }

    /// A bound per coordinate on the rounding error of [`Self::eval_derivatives`]'s point,
    /// for coordinates of magnitude ≤ `magnitude` (per axis): γₖ·magnitude with
    /// k = 3(m + n) + 1 + (m + 1)(n + 1), which covers de Casteljau and the Bernstein sums on
    /// [0, 1]², and for bicubic patches the larger bound of their Taylor form
    /// ([`crate::taylor::point_error`]).
    pub fn eval_error(&self, magnitude: DVec3) -> DVec3 {
        let levels = (self.degree_u + self.degree_v) as u32;
        let sums = crate::gamma(3 * levels + 1 + self.points.len() as u32) * magnitude;
        if self.taylor.is_some() {
            return sums.max(magnitude * crate::taylor::point_error(1.0));
        }
        sums
    }

    /// The limit normal from the interior by the expansion N(s) = Σ Nᵣ sʳ (see
    /// [`BezierPatch::normal`]); `None` if every Nᵣ is rounding noise.
    ///
    /// The sub-patch T(x, y) = S over [u, u′] × [v, v′], with u′, v′ the far edges, has (u, v)
    /// at its corner, where its Taylor coefficients are forward differences of its net
    /// (monomial conversion). Along the diagonal x = y = s, Tₓ × Tᵧ = (u′ − u)(v′ − v)·Sᵤ × Sᵥ.
    fn limit_normal(&self, u: f64, v: f64) -> Option<DVec3> {
        let (m, n) = (self.degree_u, self.degree_v);
        let far = |t: f64| if t <= 0.5 { 1.0 } else { 0.0 };
        let (u1, v1) = (far(u), far(v));
        let sign = ((u1 - u) * (v1 - v)).signum();
        let sub = self.sub_patch(u, u1, v, v1);
        // a[l][k]: coefficient of xᵏ yˡ in T(x, y).
        let rows: Vec<Vec<DVec3>> = (0..=n).map(|i| bezier_to_monomial(sub.line(i))).collect();
        let mut a = vec![DVec3::ZERO; (m + 1) * (n + 1)];
        for k in 0..=m {
            let column: Vec<DVec3> = rows.iter().map(|r| r[k]).collect();
            for (l, c) in bezier_to_monomial(&column).into_iter().enumerate() {
                a[l * (m + 1) + k] = c;
            }
        }
        // Error of aₖₗ: the sub-net carries ≤ γ₃₍ₘ₊ₙ₎ M (convex combinations of the net), the
        // k-th and l-th forward differences sum 2ᵏ⁺ˡ such terms with k + l more roundings,
        // and the binomials scale them.
        let big_m = self.max_point_norm() * 3f64.sqrt();
        let base = 3 * (m + n) as u32 + 2;
        let coef_err = |k: usize, l: usize| {
            binomial(m, k)
                * binomial(n, l)
                * 2f64.powi((k + l) as i32)
                * crate::gamma(base + (k + l) as u32)
                * big_m
        };
        // Tₓ(s, s) = Σᵣ Xᵣ sʳ with Xᵣ = Σ_{k+l=r+1} k aₖₗ; likewise Tᵧ with l aₖₗ.
        let terms = m + n;
        if terms == 0 {
            return None;
        }
        let mut x = vec![(DVec3::ZERO, 0.0); terms];
        let mut y = vec![(DVec3::ZERO, 0.0); terms];
        for l in 0..=n {
            for k in 0..=m {
                if k + l == 0 {
                    continue;
                }
                let (c, e) = (a[l * (m + 1) + k], coef_err(k, l));
                let r = k + l - 1;
                x[r].0 += c * k as f64;
                x[r].1 += e * k as f64;
                y[r].0 += c * l as f64;
                y[r].1 += e * l as f64;
            }
        }
        for r in 0..=2 * (terms - 1) {
            let mut nr = DVec3::ZERO;
            let mut err = 0.0;
            for p in r.saturating_sub(terms - 1)..=r.min(terms - 1) {
                let (xp, ex) = x[p];
                let (yq, ey) = y[r - p];
                nr += xp.cross(yq);
                err += cross_error(xp.length(), ex, yq.length(), ey, r + 1);
            }
            let len = nr.length();
            if !len.is_finite() {
                return None;
            }
            if len > NOISE_FACTOR * err {
                return Some(nr * (sign / len));
            }
        }
        None
    }

    /// (P[n][m] − P[0][0]) × (P[n][0] − P[0][m]), which is 2·Sᵤ × Sᵥ for a bilinear patch:
    /// the orientation-preserving fallback for patches without a tangent plane.
    fn net_normal(&self) -> Option<DVec3> {
        let (m, n) = (self.degree_u, self.degree_v);
        let c = (self.point(n, m) - self.point(0, 0)).cross(self.point(n, 0) - self.point(0, m));
        let len = c.length();
        (len > 0.0 && len.is_finite()).then(|| c / len)
    }

    /// The box of the control points, which contains the surface (convex-hull property).
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(&self.points)
    }

    /// Splits at u = t into the patches over [0, t] and [t, 1] in u.
    pub fn split_u(&self, t: f64) -> (BezierPatch, BezierPatch) {
        let w = self.degree_u + 1;
        let mut left = Vec::with_capacity(self.points.len());
        let mut right = Vec::with_capacity(self.points.len());
        let mut l = [DVec3::ZERO; MAX_DEGREE + 1];
        let mut r = [DVec3::ZERO; MAX_DEGREE + 1];
        for i in 0..=self.degree_v {
            split_curve(self.line(i), t, &mut l[..w], &mut r[..w]);
            left.extend_from_slice(&l[..w]);
            right.extend_from_slice(&r[..w]);
        }
        (
            Self::new(self.degree_u, self.degree_v, left),
            Self::new(self.degree_u, self.degree_v, right),
        )
    }

    /// Splits at v = t into the patches over [0, t] and [t, 1] in v.
    pub fn split_v(&self, t: f64) -> (BezierPatch, BezierPatch) {
        let (w, h) = (self.degree_u + 1, self.degree_v + 1);
        let mut left = vec![DVec3::ZERO; self.points.len()];
        let mut right = vec![DVec3::ZERO; self.points.len()];
        let mut column = [DVec3::ZERO; MAX_DEGREE + 1];
        let mut l = [DVec3::ZERO; MAX_DEGREE + 1];
        let mut r = [DVec3::ZERO; MAX_DEGREE + 1];
        for j in 0..w {
            self.column_into(j, &mut column);
            split_curve(&column[..h], t, &mut l[..h], &mut r[..h]);
            for i in 0..h {
                left[i * w + j] = l[i];
                right[i * w + j] = r[i];
            }
        }
        (
            Self::new(self.degree_u, self.degree_v, left),
            Self::new(self.degree_u, self.degree_v, right),
        )
    }

    /// Splits at (u, v) into four patches, in the order
    /// `[u ≤ s, v ≤ t], [u ≥ s, v ≤ t], [u ≤ s, v ≥ t], [u ≥ s, v ≥ t]`
    /// (quadrants over [0, s]×[0, t], [s, 1]×[0, t], [0, s]×[t, 1], [s, 1]×[t, 1]).
    pub fn split_four(&self, s: f64, t: f64) -> [BezierPatch; 4] {
        let (low_v, high_v) = self.split_v(t);
        let (a, b) = low_v.split_u(s);
        let (c, d) = high_v.split_u(s);
        [a, b, c, d]
    }

    /// One level of uniform subdivision: the `side × side` grid of patches `grid` (row-major,
    /// row = v index, column = u index) with every patch halved in u and v, as the
    /// `2·side × 2·side` grid in the same layout. Neighbouring pieces share their common edge
    /// bit for bit (both halves come from one de Casteljau split), so a model cut this way
    /// stays as watertight as it was. Panics if `grid.len() != side²`.
    pub fn halve_grid(grid: &[BezierPatch], side: usize) -> Vec<BezierPatch> {
        assert_eq!(
            grid.len(),
            side * side,
            "halve_grid: not a side × side grid"
        );
        let mut quarters: Vec<[Option<BezierPatch>; 4]> = grid
            .iter()
            .map(|net| {
                let (left, right) = net.split_u(0.5);
                let (lb, lt) = left.split_v(0.5);
                let (rb, rt) = right.split_v(0.5);
                [Some(lb), Some(rb), Some(lt), Some(rt)]
            })
            .collect();
        let row = 2 * side;
        (0..row * row)
            .filter_map(|k| {
                let (iu, iv) = (k % row, k / row);
                quarters[(iv / 2) * side + iu / 2][(iv % 2) * 2 + iu % 2].take()
            })
            .collect()
    }

    /// The piece over [u0, u1] × [v0, v1], reparameterised to [0, 1]²: line by line
    /// [`crate::subsegment_curve`] in u, then column by column in v (blossoming, no division).
    ///
    /// Any reals: a reversed interval (u0 > u1) reverses that direction — and so flips
    /// ∂S/∂u × ∂S/∂v when exactly one interval is reversed — and intervals outside [0, 1]
    /// extrapolate the polynomial surface. Error for intervals inside [0, 1]:
    /// ≤ γ₃₍ₘ₊ₙ₎·max‖P‖ per coordinate, as for evaluation.
    pub fn sub_patch(&self, u0: f64, u1: f64, v0: f64, v1: f64) -> BezierPatch {
        let (w, h) = (self.degree_u + 1, self.degree_v + 1);
        let mut points = vec![DVec3::ZERO; self.points.len()];
        for i in 0..h {
            subsegment_curve(self.line(i), u0, u1, &mut points[i * w..(i + 1) * w]);
        }
        let mut column = [DVec3::ZERO; MAX_DEGREE + 1];
        let mut piece = [DVec3::ZERO; MAX_DEGREE + 1];
        for j in 0..w {
            for i in 0..h {
                column[i] = points[i * w + j];
            }
            subsegment_curve(&column[..h], v0, v1, &mut piece[..h]);
            for i in 0..h {
                points[i * w + j] = piece[i];
            }
        }
        Self::new(self.degree_u, self.degree_v, points)
    }

    /// Column `j` of the net (the points P[0..=n][j], a curve in v) into `out[..=n]`.
    fn column_into(&self, j: usize, out: &mut [DVec3]) {
        let w = self.degree_u + 1;
        for i in 0..=self.degree_v {
            out[i] = self.points[i * w + j];
        }
    }

    /// The flatness F: the largest distance of a control point from the bilinear interpolant
    /// L of the four corners, F = maxᵢⱼ ‖Pᵢⱼ − L(j/m, i/n)‖.
    ///
    /// **What it bounds.** Bernstein polynomials reproduce bilinear functions
    /// (Σᵢ Σⱼ Bᵢⁿ(v) Bⱼᵐ(u) L(j/m, i/n) = L(u, v)), so
    /// ‖S(u, v) − L(u, v)‖ ≤ F for all (u, v) ∈ [0, 1]²: the surface lies within F of the
    /// bilinear patch of its corners. Exact up to rounding (≈ ε·max‖P‖).
    ///
    /// **How it shrinks.** With the second differences D_uu, D_vv of
    /// [`BezierPatch::second_differences`], F ≤ ⌊m²/4⌋/2 · D_uu + ⌊n²/4⌋/2 · D_vv (discrete
    /// Green's function of Δ² on a line, applied along the lines and then along the end
    /// columns). A piece of width w_u × w_v in parameter space has D_uu scaled by ≤ w_u² and
    /// D_vv by ≤ w_v² (its second differences are convex combinations of the parent's, times
    /// w²; G. Wang, 1984, as used by D. Filip, R. Magedson and R. Markot, "Surface algorithms
    /// using bounds on derivatives", CAGD 3(4), 1986), so every halving in both directions
    /// divides the bound by 4 — the a-priori depth of [`BezierPatch::subdivision_depth`].
    pub fn flatness(&self) -> f64 {
        let (m, n) = (self.degree_u, self.degree_v);
        let corners = [
            self.point(0, 0),
            self.point(0, m),
            self.point(n, 0),
            self.point(n, m),
        ];
        let fraction = |k: usize, d: usize| if d == 0 { 0.0 } else { k as f64 / d as f64 };
        let mut worst: f64 = 0.0;
        for i in 0..=n {
            let t = fraction(i, n);
            let start = corners[0].lerp(corners[2], t);
            let end = corners[1].lerp(corners[3], t);
            for j in 0..=m {
                let l = start.lerp(end, fraction(j, m));
                worst = worst.max((self.point(i, j) - l).length());
            }
        }
        worst
    }

    /// `(D_uu, D_vv)`: the largest norms of the second differences of the control points along
    /// the lines, ‖Pᵢ,ⱼ − 2Pᵢ,ⱼ₊₁ + Pᵢ,ⱼ₊₂‖, and across them, ‖Pᵢ,ⱼ − 2Pᵢ₊₁,ⱼ + Pᵢ₊₂,ⱼ‖ (0 for degree < 2 in that direction). The control
    /// points of ∂²S/∂u² are m(m − 1) times the former, so ‖∂²S/∂u²‖ ≤ m(m − 1)·D_uu.
    pub fn second_differences(&self) -> (f64, f64) {
        let (m, n) = (self.degree_u, self.degree_v);
        let mut d_uu: f64 = 0.0;
        let mut d_vv: f64 = 0.0;
        for i in 0..=n {
            for j in 0..=m {
                let p = self.point(i, j);
                if j + 2 <= m {
                    let d = p - 2.0 * self.point(i, j + 1) + self.point(i, j + 2);
                    d_uu = d_uu.max(d.length());
                }
                if i + 2 <= n {
                    let d = p - 2.0 * self.point(i + 1, j) + self.point(i + 2, j);
                    d_vv = d_vv.max(d.length());
                }
            }
        }
        (d_uu, d_vv)
    }

    /// `(k_u, k_v)` such that every piece of the uniform grid of 2^k_u × 2^k_v sub-patches
    /// has [`flatness`](BezierPatch::flatness) ≤ `tolerance` (an absolute distance), from the
    /// a-priori bound F ≤ ⌊m²/4⌋/2 · 4^−k_u · D_uu + ⌊n²/4⌋/2 · 4^−k_v · D_vv, each term
    /// given half the tolerance. Clamped to [`MAX_SUBDIVISION_DEPTH`] (also for a tolerance
    /// that is not positive, or NaN). Up to rounding in computing the pieces (≈ ε·max‖P‖).
    pub fn subdivision_depth(&self, tolerance: f64) -> (u32, u32) {
        let (d_uu, d_vv) = self.second_differences();
        let depth = |degree: usize, d: f64| {
            let c = (degree * degree / 4) as f64 / 2.0 * d;
            let mut k = 0;
            let mut bound = c;
            while (tolerance.is_nan() || bound > 0.5 * tolerance) && k < MAX_SUBDIVISION_DEPTH {
                bound *= 0.25;
                k += 1;
            }
            k
        };
        (depth(self.degree_u, d_uu), depth(self.degree_v, d_vv))
    }

    /// The same surface at degree m + 1 in u (every line degree-elevated); `None` at
    /// [`MAX_DEGREE`].
    pub fn elevated_u(&self) -> Option<BezierPatch> {
        if self.degree_u >= MAX_DEGREE {
            return None;
        }
        let w = self.degree_u + 2;
        let mut points = vec![DVec3::ZERO; w * (self.degree_v + 1)];
        for i in 0..=self.degree_v {
            elevate_curve(self.line(i), &mut points[i * w..(i + 1) * w]);
        }
        Some(Self::new(self.degree_u + 1, self.degree_v, points))
    }

    /// The same surface at degree n + 1 in v; `None` at [`MAX_DEGREE`].
    pub fn elevated_v(&self) -> Option<BezierPatch> {
        Some(self.transposed().elevated_u()?.transposed())
    }

    /// The same surface with u and v exchanged: `Pᵀ[j][i] = P[i][j]`.
    pub fn transposed(&self) -> BezierPatch {
        Self::from_fn(self.degree_v, self.degree_u, |i, j| self.point(j, i))
    }

    /// Applies an affine map to the control points; Bézier patches are affinely invariant,
    /// so this maps the surface exactly.
    pub fn transformed(&self, m: &DAffine3) -> BezierPatch {
        Self::new(
            self.degree_u,
            self.degree_v,
            self.points.iter().map(|p| m.transform_point3(*p)).collect(),
        )
    }
}

/// The cubic Bernstein polynomials Bᵢ³(t) and their derivatives
/// dBᵢ³/dt = 3(Bᵢ₋₁² − Bᵢ²).
///
/// Generic over the number type so that [`F64x2`] lanes evaluate it with the operations of
/// the scalar code.
#[inline(always)]
fn cubic_basis<T>(t: T) -> ([T; 4], [T; 4])
where
    T: Copy + From<f64> + Sub<Output = T> + Mul<Output = T>,
{
    let c = T::from;
    let s = c(1.0) - t;
    let (s2, t2) = (s * s, t * t);
    (
        [s2 * s, c(3.0) * s2 * t, c(3.0) * s * t2, t2 * t],
        [
            c(-3.0) * s2,
            c(3.0) * s * (s - c(2.0) * t),
            c(3.0) * t * (c(2.0) * s - t),
            c(3.0) * t2,
        ],
    )
}

/// The Bernstein polynomials Bⱼⁿ(t) of degree n ≤ 3 with their first and second
/// derivatives, in entries 0..=n (the rest zero); for n = 3 those of [`cubic_basis`] and
/// [`cubic_second_derivative_basis`]. Degrees above 3 get the cubic ones (callers sum only
/// degrees ≤ 3).
#[inline]
fn low_degree_basis(n: usize, t: f64) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let s = 1.0 - t;
    match n {
        0 => ([1.0, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]),
        1 => ([s, t, 0.0, 0.0], [-1.0, 1.0, 0.0, 0.0], [0.0; 4]),
        2 => (
            [s * s, 2.0 * s * t, t * t, 0.0],
            [-2.0 * s, 2.0 * (s - t), 2.0 * t, 0.0],
            [2.0, -4.0, 2.0, 0.0],
        ),
        _ => {
            let (b, d) = cubic_basis(t);
            (b, d, cubic_second_derivative_basis(t))
        }
    }
}

/// The second derivatives of the cubic Bernstein polynomials,
/// d²Bᵢ³/dt² = 6(Bᵢ₋₂¹ − 2Bᵢ₋₁¹ + Bᵢ¹) = (6s, 6(t − 2s), 6(s − 2t), 6t) with s = 1 − t.
#[inline(always)]
fn cubic_second_derivative_basis<T>(t: T) -> [T; 4]
where
    T: Copy + From<f64> + Sub<Output = T> + Mul<Output = T>,
{
    let c = T::from;
    let s = c(1.0) - t;
    [
        c(6.0) * s,
        c(6.0) * (t - c(2.0) * s),
        c(6.0) * (s - c(2.0) * t),
        c(6.0) * t,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{bernstein, gamma, parse_bpt};
    use glam::{DMat3, DQuat};
    use proptest::prelude::*;

    fn teapot() -> Vec<BezierPatch> {
        parse_bpt(include_str!("../../../assets/teapot.bpt"), "teapot.bpt").unwrap()
    }

    /// Σᵢ Σⱼ Bᵢⁿ(v) Bⱼᵐ(u) P[i][j], the definition.
    fn by_definition(p: &BezierPatch, u: f64, v: f64) -> DVec3 {
        let (m, n) = (p.degree_u(), p.degree_v());
        let mut s = DVec3::ZERO;
        for i in 0..=n {
            for j in 0..=m {
                s += bernstein(i, n, v) * bernstein(j, m, u) * p.point(i, j);
            }
        }
        s
    }

    /// The evaluation error bound γ₃₍ₘ₊ₙ₎·max‖P‖ (per coordinate), as a norm.
    fn eval_bound(p: &BezierPatch) -> f64 {
        gamma(3 * (p.degree_u() + p.degree_v()) as u32 + 2) * p.max_point_norm() * 3f64.sqrt()
    }

    /// sup ‖∂ᵃ_u ∂ᵇ_v S‖ ≤ m!/(m−a)!·n!/(n−b)!·max‖Δᵃ_u Δᵇ_v P‖ (convex hull of the
    /// derivative patch's control points).
    fn partial_bound(p: &BezierPatch, a: usize, b: usize) -> f64 {
        let (m, n) = (p.degree_u(), p.degree_v());
        if a > m || b > n {
            return 0.0;
        }
        let mut net: Vec<Vec<DVec3>> = (0..=n).map(|i| p.line(i).to_vec()).collect();
        for _ in 0..a {
            for line in &mut net {
                *line = line.windows(2).map(|w| w[1] - w[0]).collect();
            }
        }
        for _ in 0..b {
            net = net
                .windows(2)
                .map(|w| w[0].iter().zip(&w[1]).map(|(x, y)| *y - *x).collect())
                .collect();
        }
        let falling = |d: usize, k: usize| (d - k + 1..=d).map(|x| x as f64).product::<f64>();
        let max = net.iter().flatten().map(|d| d.length()).fold(0.0, f64::max);
        falling(m, a) * falling(n, b) * max
    }

    /// The angle between two vectors, accurate also when tiny (acos of the dot product
    /// loses everything below ~1e-8).
    fn angle(a: DVec3, b: DVec3) -> f64 {
        a.cross(b).length().atan2(a.dot(b))
    }

    #[test]
    fn halved_grids_cover_the_patch_with_shared_edges() {
        let p = BezierPatch::from_fn(3, 2, |i, j| {
            DVec3::new(j as f64, i as f64 + 0.3 * j as f64, ((i * j) as f64).sin())
        });
        let mut grid = vec![p.clone()];
        for level in 0..3 {
            grid = BezierPatch::halve_grid(&grid, 1 << level);
        }
        let side = 8;
        assert_eq!(grid.len(), side * side);
        let h = 1.0 / side as f64;
        for (k, piece) in grid.iter().enumerate() {
            let (iu, iv) = (k % side, k / side);
            for (s, t) in [(0.0, 0.0), (0.5, 0.25), (1.0, 1.0)] {
                let parent = p.eval((iu as f64 + s) * h, (iv as f64 + t) * h);
                assert!((piece.eval(s, t) - parent).length() < 1e-13, "piece {k}");
            }
            // The right neighbour's first column is this piece's last, bit for bit.
            if iu + 1 < side {
                let right = &grid[k + 1];
                for i in 0..=2 {
                    assert_eq!(piece.point(i, 3), right.point(i, 0));
                }
            }
            if iv + 1 < side {
                let above = &grid[k + side];
                for j in 0..=3 {
                    assert_eq!(piece.point(2, j), above.point(0, j));
                }
            }
        }
    }

    #[test]
    fn bicubic_derivatives_match_de_casteljau() {
        let patch = BezierPatch::from_fn(3, 3, |i, j| {
            DVec3::new(
                j as f64 + 0.1 * i as f64,
                (i * j) as f64 * 0.3,
                (i + 2 * j) as f64 - 1.5,
            )
        });
        for (u, v) in [(0.0, 0.0), (1.0, 1.0), (0.3, 0.8), (-0.2, 1.1), (0.5, 0.25)] {
            let a = patch.eval_derivatives(u, v);
            let b = patch.eval_derivatives_de_casteljau(u, v);
            assert!((a.point - b.point).length() < 1e-13);
            assert!((a.du - b.du).length() < 1e-12 && (a.dv - b.dv).length() < 1e-12);
            let a2 = patch.eval_second_derivatives(u, v);
            let b2 = patch.eval_second_derivatives_de_casteljau(u, v);
            // The Taylor form (first derivatives) and the Bernstein sums (second) agree
            // within their rounding.
            assert!((a2.point - a.point).length() < 1e-13);
            assert!((a2.du - a.du).length() < 1e-12 && (a2.dv - a.dv).length() < 1e-12);
            for (x, y) in [(a2.duu, b2.duu), (a2.duv, b2.duv), (a2.dvv, b2.dvv)] {
                assert!((x - y).length() < 1e-11, "{x} vs {y}");
            }
        }
    }

    /// Every degree pair up to (3, 3), degree 0 included: the Bernstein sums agree with de
    /// Casteljau within both evaluations' rounding bounds, γₖ·Σ|basis|·max‖P‖ each with
    /// k = 3(m + n) + 1 + (m + 1)(n + 1) (see `eval_derivatives`) and Σ|basis| ≤ 1, 2m, 2n,
    /// 4m(m − 1), 4mn, 4n(n − 1) for S and its derivatives, on [−0.5, 1.5]² (Newton's
    /// region), where Σ|Bⱼⁿ| ≤ 2ⁿ at most: a factor 8 more.
    #[test]
    fn low_degree_sums_match_de_casteljau() {
        let mut rng = crate::test_util::Rng::new(23);
        for m in 0..=3usize {
            for n in 0..=3usize {
                let points = (0..(m + 1) * (n + 1))
                    .map(|_| 4.0 * rng.unit_vector())
                    .collect();
                let p = BezierPatch::new(m, n, points);
                let (mf, nf) = (m as f64, n as f64);
                let k = (3 * (m + n) + 1 + (m + 1) * (n + 1)) as u32;
                let bound = |scale: f64| {
                    2.0 * 8.0 * gamma(k) * scale.max(1.0) * p.max_point_norm() * 3f64.sqrt()
                };
                for _ in 0..50 {
                    let (u, v) = (2.0 * rng.next_f64() - 0.5, 2.0 * rng.next_f64() - 0.5);
                    let a = p.eval_second_derivatives(u, v);
                    let b = p.eval_second_derivatives_de_casteljau(u, v);
                    // The sums' first derivatives are the same with or without the second
                    // (bicubic patches evaluate them in the Taylor form: see
                    // `taylor_form_is_the_patch_within_its_bound`).
                    let first = p.low_degree_sums::<false>(u, v);
                    assert_eq!((first.point, first.du, first.dv), (a.point, a.du, a.dv));
                    for (x, y, scale) in [
                        (a.point, b.point, 1.0),
                        (a.du, b.du, 2.0 * mf),
                        (a.dv, b.dv, 2.0 * nf),
                        (a.duu, b.duu, 4.0 * mf * (mf - 1.0)),
                        (a.duv, b.duv, 4.0 * mf * nf),
                        (a.dvv, b.dvv, 4.0 * nf * (nf - 1.0)),
                    ] {
                        assert!(
                            (x - y).length() <= bound(scale),
                            "({m}, {n}) at ({u}, {v}): {x} vs {y}"
                        );
                    }
                }
            }
        }
    }

    /// The lanes of [`BezierPatch::bicubic_sums`] are bit-identical to the scalar sums of
    /// [`BezierPatch::low_degree_sums`] on the teapot, over Newton's whole region
    /// [−0.5, 1.5]² (negative basis values there), at the corners, at −0 (whose sign the
    /// additions to the zero accumulators keep), and for a patch with zero coordinates.
    #[test]
    fn bicubic_lanes_match_the_scalar_sums_bit_for_bit() {
        let bits = |v: &[DVec3]| -> Vec<u64> {
            v.iter()
                .flat_map(|d| d.to_array().map(f64::to_bits))
                .collect()
        };
        let mut patches = teapot();
        patches.push(BezierPatch::from_fn(3, 3, |i, j| {
            DVec3::new(j as f64, 0.0, -(i as f64))
        }));
        let mut rng = crate::test_util::Rng::new(11);
        let mut params = vec![
            (0.0, 0.0),
            (1.0, 1.0),
            (-0.0, 1.0),
            (1.0, -0.0),
            (-0.5, 1.5),
        ];
        params.extend((0..40).map(|_| (2.0 * rng.next_f64() - 0.5, 2.0 * rng.next_f64() - 0.5)));
        for p in &patches {
            for &(u, v) in &params {
                let r = p.low_degree_sums::<true>(u, v);
                let d = p.bicubic_sums::<false>(u, v).unwrap();
                let d2 = p.eval_second_derivatives(u, v);
                assert_eq!(
                    bits(&[d.point, d.du, d.dv]),
                    bits(&[r.point, r.du, r.dv]),
                    "at ({u}, {v})"
                );
                assert_eq!(
                    bits(&[d2.point, d2.du, d2.dv, d2.duu, d2.duv, d2.dvv]),
                    bits(&[r.point, r.du, r.dv, r.duu, r.duv, r.dvv]),
                    "at ({u}, {v})"
                );
            }
        }
    }

    #[test]
    fn hyperbolic_paraboloid_analytic() {
        // S(u, v) = (u, v, uv): Sᵤ = (1, 0, v), Sᵥ = (0, 1, u), Sᵤᵥ = (0, 0, 1),
        // N ∝ (−v, −u, 1).
        let p = BezierPatch::new(
            1,
            1,
            vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 1.0)],
        );
        for (u, v) in [(0.0, 0.0), (0.25, 0.5), (1.0, 0.75), (0.5, 1.0)] {
            let d = p.eval_second_derivatives(u, v);
            assert_eq!(d.point, DVec3::new(u, v, u * v));
            assert_eq!(d.du, DVec3::new(1.0, 0.0, v));
            assert_eq!(d.dv, DVec3::new(0.0, 1.0, u));
            assert_eq!((d.duu, d.duv, d.dvv), (DVec3::ZERO, DVec3::Z, DVec3::ZERO));
            let n = p.normal(u, v);
            assert!((n - DVec3::new(-v, -u, 1.0).normalize()).length() < 1e-15);
        }
        // Four corners only: the patch is its own bilinear interpolant.
        assert_eq!(p.flatness(), 0.0);
        assert_eq!(p.second_differences(), (0.0, 0.0));
        assert_eq!(p.subdivision_depth(1e-9), (0, 0));
    }

    #[test]
    fn teapot_eval_orders_agree_with_definition() {
        for (k, p) in teapot().iter().enumerate() {
            let bound = eval_bound(p);
            for a in 0..=8 {
                for b in 0..=8 {
                    let (u, v) = (a as f64 / 8.0, b as f64 / 8.0);
                    let exact = by_definition(p, u, v);
                    // Two computations, each within `bound`; the reference adds its own
                    // rounding (16 terms of relative error γ₈): 2·bound is generous.
                    assert!((p.eval(u, v) - exact).length() <= 2.0 * bound, "patch {k}");
                    assert!((p.eval_vu(u, v) - p.eval(u, v)).length() <= 2.0 * bound);
                }
            }
        }
    }

    /// A bilinear patch whose first line collapses to the apex: the planar triangle
    /// (0,0,0), (1,0,0), (0,1,0) traversed with Sᵤ × Sᵥ ∝ (C − B) × (B − A) = −Z.
    fn triangle() -> BezierPatch {
        BezierPatch::new(1, 1, vec![DVec3::ZERO, DVec3::ZERO, DVec3::X, DVec3::Y])
    }

    #[test]
    fn collapsed_lines_on_every_side() {
        let t = triangle();
        // v = 0 collapsed; the transpose has u = 0 collapsed and the opposite orientation;
        // reversing v moves the collapsed line to v = 1 (opposite orientation too).
        let cases = [
            (t.clone(), -DVec3::Z),
            (t.transposed(), DVec3::Z),
            (t.sub_patch(0.0, 1.0, 1.0, 0.0), DVec3::Z),
            (t.transposed().sub_patch(1.0, 0.0, 0.0, 1.0), -DVec3::Z),
        ];
        for (k, (p, expect)) in cases.iter().enumerate() {
            for u in [0.0, 0.3, 0.5, 1.0] {
                for v in [0.0, 0.4, 1.0] {
                    let n = p.normal(u, v);
                    assert!(
                        (n - *expect).length() < 1e-12,
                        "case {k} at ({u}, {v}): {n}"
                    );
                }
            }
        }
    }

    #[test]
    fn corner_where_two_boundary_lines_collapse() {
        // Line 0 and column 0 both collapse to the origin, so Sᵤ = Sᵥ = 0 at (0, 0) and the
        // expansion has to reach N₂ = Xᵢ × Yᵢ. The patch is planar (z = 0): the corner normal
        // must equal the interior one exactly.
        let p = BezierPatch::from_fn(3, 3, |i, j| {
            let (i, j) = (i as f64, j as f64);
            DVec3::new(i * j, i * j * (1.0 + j) / 2.0, 0.0)
        });
        let d = p.eval_derivatives(0.0, 0.0);
        assert_eq!((d.du, d.dv), (DVec3::ZERO, DVec3::ZERO));
        let interior = p.normal(0.5, 0.5);
        assert!((interior.z.abs() - 1.0).abs() < 1e-15);
        for (u, v) in [(0.0, 0.0), (0.0, 0.5), (0.5, 0.0), (0.0, 1.0), (1.0, 0.0)] {
            assert_eq!(p.normal(u, v), interior, "at ({u}, {v})");
        }
    }

    #[test]
    fn patches_without_tangent_plane_stay_finite() {
        let point = BezierPatch::from_fn(3, 3, |_, _| DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(point.normal(0.5, 0.5), DVec3::Z);
        let line = BezierPatch::from_fn(2, 3, |i, j| DVec3::splat((i + j) as f64));
        let n = line.normal(0.2, 0.9);
        assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-15);
        // Non-finite parameters or points: still a unit vector, no NaN.
        let p = triangle();
        assert!(p.normal(f64::NAN, 0.5).is_finite());
        let bad = BezierPatch::new(1, 1, vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::INFINITY]);
        assert!(bad.normal(0.5, 0.5).is_finite());
    }

    #[test]
    fn teapot_pole_normals() {
        let patches = teapot();
        // Lid knob 21–24 (+z outward at the top), bottom 29–32 (−z outward).
        for (range, expect) in [(20..24, DVec3::Z), (28..32, -DVec3::Z)] {
            for k in range {
                let p = &patches[k];
                assert!(
                    p.line(0).iter().all(|q| *q == p.point(0, 0)),
                    "patch {k} not collapsed"
                );
                for a in 0..=8 {
                    let u = a as f64 / 8.0;
                    let pole = p.normal(u, 0.0);
                    // The pole of a surface of revolution whose next line lies in the plane
                    // z = const: the normal is exactly axial (up to rounding).
                    assert!(
                        (pole - expect).length() < 1e-12,
                        "patch {} u={u}: {pole}",
                        k + 1
                    );
                    // Continuity: nearby interior normals approach it linearly in v.
                    for v in [1e-2, 1e-4, 1e-6, 1e-9] {
                        let near = p.normal(u, v);
                        assert!(
                            angle(near, pole) <= 4.0 * v + 1e-6,
                            "patch {} u={u} v={v}: {}",
                            k + 1,
                            angle(near, pole)
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn teapot_interior_normals_are_the_cross_product() {
        for p in teapot() {
            for (u, v) in [(0.5, 0.5), (0.1, 0.9), (0.9, 0.3)] {
                let d = p.eval_derivatives(u, v);
                let expect = d.du.cross(d.dv).normalize();
                assert!((p.normal(u, v) - expect).length() < 1e-15);
            }
        }
    }

    #[test]
    fn subdivision_depth_meets_every_tolerance() {
        // The contract of `subdivision_depth`: for tolerance 0.1ⁱ · size, every piece of the
        // uniform grid has flatness ≤ tolerance — and the flatness bounds the surface.
        let patches = teapot();
        for k in [4usize, 12, 16, 20] {
            let p = &patches[k];
            let size = p.bounds().diagonal();
            for i in 1..=4 {
                let tol = 0.1f64.powi(i) * size;
                let (ku, kv) = p.subdivision_depth(tol);
                let (nu, nv) = (1usize << ku, 1usize << kv);
                let mut worst: f64 = 0.0;
                for a in 0..nu {
                    for b in 0..nv {
                        let (u0, u1) = (a as f64 / nu as f64, (a + 1) as f64 / nu as f64);
                        let (v0, v1) = (b as f64 / nv as f64, (b + 1) as f64 / nv as f64);
                        worst = worst.max(p.sub_patch(u0, u1, v0, v1).flatness());
                    }
                }
                assert!(
                    worst <= tol,
                    "patch {} tol {tol}: {worst} at ({ku}, {kv})",
                    k + 1
                );
                // Not absurdly conservative: one level less in both would often fail, but the
                // bound only promises ≤; check we are within a factor 64 of the tolerance.
                assert!(
                    worst >= tol / 64.0 || (ku, kv) == (0, 0),
                    "patch {} over-split",
                    k + 1
                );
            }
        }
        // Degenerate tolerances clamp instead of looping.
        let p = &patches[0];
        assert_eq!(
            p.subdivision_depth(0.0),
            (MAX_SUBDIVISION_DEPTH, MAX_SUBDIVISION_DEPTH)
        );
        assert_eq!(p.subdivision_depth(f64::NAN).0, MAX_SUBDIVISION_DEPTH);
    }

    #[test]
    fn split_four_quadrant_order() {
        let p = &teapot()[5];
        let q = p.split_four(0.25, 0.75);
        let maps = [
            (0.0, 0.25, 0.0, 0.75),
            (0.25, 1.0, 0.0, 0.75),
            (0.0, 0.25, 0.75, 1.0),
            (0.25, 1.0, 0.75, 1.0),
        ];
        for (piece, (u0, u1, v0, v1)) in q.iter().zip(maps) {
            for (s, t) in [(0.0, 0.0), (0.5, 0.5), (1.0, 0.3)] {
                let parent = p.eval(u0 + s * (u1 - u0), v0 + t * (v1 - v0));
                assert!((piece.eval(s, t) - parent).length() < 1e-14);
            }
        }
        assert!(p.elevated_u().unwrap().elevated_v().is_some());
        let top = BezierPatch::from_fn(MAX_DEGREE, 1, |i, j| DVec3::new(j as f64, i as f64, 0.0));
        assert!(top.elevated_u().is_none());
        assert!(top.elevated_v().is_some());
    }

    fn arb_patch() -> impl Strategy<Value = BezierPatch> {
        (1usize..=4, 1usize..=4).prop_flat_map(|(m, n)| {
            prop::collection::vec(prop::array::uniform3(-5.0..5.0f64), (m + 1) * (n + 1)).prop_map(
                move |pts| BezierPatch::new(m, n, pts.into_iter().map(DVec3::from_array).collect()),
            )
        })
    }

    fn unit() -> std::ops::Range<f64> {
        0.0..1.0
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        #[test]
        fn both_orders_and_definition_agree(p in arb_patch(), u in unit(), v in unit()) {
            let b = eval_bound(&p);
            prop_assert!((p.eval(u, v) - p.eval_vu(u, v)).length() <= 2.0 * b);
            prop_assert!((p.eval(u, v) - by_definition(&p, u, v)).length() <= 2.0 * b + 1e-14);
            let d = p.eval_derivatives_de_casteljau(u, v);
            let d2 = p.eval_second_derivatives_de_casteljau(u, v);
            prop_assert_eq!((d.point, d.du, d.dv), (d2.point, d2.du, d2.dv));
            // The fast path (the Taylor form for bicubic patches) agrees within both
            // evaluations' bounds.
            let fast = p.eval_derivatives(u, v);
            let (e_du, e_dv) = p.first_derivative_error();
            let magnitude = p.points().iter().fold(DVec3::ZERO, |m, q| m.max(q.abs()));
            let fast_bound = b + p.eval_error(magnitude).length();
            prop_assert!((fast.point - d.point).length() <= fast_bound + 1e-14);
            prop_assert!((fast.du - d.du).length() <= 2.0 * e_du + 1e-14);
            prop_assert!((fast.dv - d.dv).length() <= 2.0 * e_dv + 1e-14);
            // And for the second derivatives: the same first ones up to both bounds, second
            // ones within twice the bound of a second difference (four values of error ≤ b
            // each) scaled by the degree factor m(m − 1), mn or n(n − 1).
            let fast2 = p.eval_second_derivatives(u, v);
            prop_assert!((fast.point - fast2.point).length() <= fast_bound + b + 1e-14);
            prop_assert!((fast.du - fast2.du).length() <= 2.0 * e_du + 1e-14);
            prop_assert!((fast.dv - fast2.dv).length() <= 2.0 * e_dv + 1e-14);
            let (m, n) = (p.degree_u() as f64, p.degree_v() as f64);
            let e2 = |factor: f64| 2.0 * 4.0 * factor * b + 1e-13;
            prop_assert!((fast2.duu - d2.duu).length() <= e2(m * (m - 1.0)));
            prop_assert!((fast2.duv - d2.duv).length() <= e2(m * n));
            prop_assert!((fast2.dvv - d2.dvv).length() <= e2(n * (n - 1.0)));
        }

        #[test]
        fn pieces_agree_with_parent(p in arb_patch(), s in 0.01..0.99f64, t in 0.01..0.99f64,
                                    x in unit(), y in unit(),
                                    u0 in -0.25..1.25f64, u1 in -0.25..1.25f64, v0 in -0.25..1.25f64, v1 in -0.25..1.25f64) {
            // Splits are convex combinations: the pieces agree within twice the evaluation
            // bound (each side rounds). Sub-patches over intervals reaching 0.25 outside
            // [0, 1] extrapolate, amplifying rounding by ≤ (|t| + |1 − t|)^(m+n) ≤ 1.5⁸ ≈ 26.
            let b = eval_bound(&p);
            let (l, r) = p.split_u(s);
            prop_assert!((l.eval(x, y) - p.eval(x * s, y)).length() <= 3.0 * b);
            prop_assert!((r.eval(x, y) - p.eval(s + x * (1.0 - s), y)).length() <= 3.0 * b);
            let (l, r) = p.split_v(t);
            prop_assert!((l.eval(x, y) - p.eval(x, y * t)).length() <= 3.0 * b);
            prop_assert!((r.eval(x, y) - p.eval(x, t + y * (1.0 - t))).length() <= 3.0 * b);
            let quads = p.split_four(s, t);
            let (um, vm) = (s + x * (1.0 - s), y * t);
            prop_assert!((quads[1].eval(x, y) - p.eval(um, vm)).length() <= 4.0 * b);
            let sub = p.sub_patch(u0, u1, v0, v1);
            let parent = p.eval(u0 + x * (u1 - u0), v0 + y * (v1 - v0));
            prop_assert!((sub.eval(x, y) - parent).length() <= 64.0 * b);
        }

        #[test]
        fn convex_hull_property(p in arb_patch(), u in unit(), v in unit()) {
            let b = p.bounds().padded(eval_bound(&p));
            prop_assert!(b.contains(p.eval(u, v)));
        }

        #[test]
        fn derivatives_match_finite_differences(p in arb_patch(), u in 0.01..0.99f64, v in 0.01..0.99f64) {
            // Central differences with h = 1e-3 (u ± h stays a polynomial evaluation, also
            // just outside [0, 1]). Truncation: h²/6·sup‖∂³‖ for first derivatives, h²/12·
            // sup‖∂⁴‖ for pure second ones, h²/6·(sup‖S_uuuv‖ + sup‖S_uvvv‖) for the mixed one
            // (Taylor remainders, sup bounds from control-point differences). Rounding: e/h
            // and 4e/h², e/h² (four values over 4h²), with e the evaluation error bound.
            let h = 1e-3;
            let e = eval_bound(&p);
            let f = |a: f64, b: f64| p.eval(a, b);
            let d = p.eval_second_derivatives(u, v);
            let fd_u = (f(u + h, v) - f(u - h, v)) / (2.0 * h);
            let fd_v = (f(u, v + h) - f(u, v - h)) / (2.0 * h);
            let fd_uu = (f(u + h, v) - 2.0 * f(u, v) + f(u - h, v)) / (h * h);
            let fd_vv = (f(u, v + h) - 2.0 * f(u, v) + f(u, v - h)) / (h * h);
            let fd_uv = (f(u + h, v + h) - f(u + h, v - h) - f(u - h, v + h) + f(u - h, v - h)) / (4.0 * h * h);
            let h2 = h * h;
            let tol_u = h2 / 6.0 * partial_bound(&p, 3, 0) + e / h + 1e-13;
            let tol_v = h2 / 6.0 * partial_bound(&p, 0, 3) + e / h + 1e-13;
            let tol_uu = h2 / 12.0 * partial_bound(&p, 4, 0) + 4.0 * e / h2 + 1e-10;
            let tol_vv = h2 / 12.0 * partial_bound(&p, 0, 4) + 4.0 * e / h2 + 1e-10;
            let tol_uv = h2 / 6.0 * (partial_bound(&p, 3, 1) + partial_bound(&p, 1, 3)) + e / h2 + 1e-10;
            prop_assert!((d.du - fd_u).length() <= tol_u, "du {} vs {}", d.du, fd_u);
            prop_assert!((d.dv - fd_v).length() <= tol_v, "dv {} vs {}", d.dv, fd_v);
            prop_assert!((d.duu - fd_uu).length() <= tol_uu, "duu {} vs {}", d.duu, fd_uu);
            prop_assert!((d.dvv - fd_vv).length() <= tol_vv, "dvv {} vs {}", d.dvv, fd_vv);
            prop_assert!((d.duv - fd_uv).length() <= tol_uv, "duv {} vs {}", d.duv, fd_uv);
        }

        #[test]
        fn affine_invariance(p in arb_patch(), u in unit(), v in unit(),
                             cols in prop::array::uniform9(-2.0..2.0f64), shift in prop::array::uniform3(-5.0..5.0f64)) {
            let linear = DMat3::from_cols_array(&cols);
            prop_assume!(linear.determinant().abs() > 0.1);
            let m = DAffine3::from_mat3_translation(linear, DVec3::from_array(shift));
            let q = p.transformed(&m);
            prop_assert!((q.eval(u, v) - m.transform_point3(p.eval(u, v))).length() <= 1e-10);
            // Normals transform by the cofactor matrix det(M)·M⁻ᵀ; compare where the tangent
            // plane is well defined (‖Sᵤ × Sᵥ‖ not tiny relative to ‖Sᵤ‖‖Sᵥ‖).
            let d = p.eval_derivatives(u, v);
            let n = d.du.cross(d.dv);
            prop_assume!(n.length() > 1e-3 * d.du.length() * d.dv.length() && n.length() > 1e-6);
            let expect = (linear.inverse().transpose() * p.normal(u, v)).normalize() * linear.determinant().signum();
            let got = q.normal(u, v);
            prop_assert!((got - expect).length() <= 1e-8, "{} vs {}", got, expect);
        }

        #[test]
        fn rotation_maps_normals(p in arb_patch(), u in unit(), v in unit(), axis in prop::array::uniform3(-1.0..1.0f64), a in 0.0..std::f64::consts::TAU) {
            let axis = DVec3::from_array(axis);
            prop_assume!(axis.length() > 0.1);
            let rot = DQuat::from_axis_angle(axis.normalize(), a);
            let q = p.transformed(&DAffine3::from_quat(rot));
            let d = p.eval_derivatives(u, v);
            prop_assume!(d.du.cross(d.dv).length() > 1e-3 * d.du.length() * d.dv.length());
            prop_assert!((q.normal(u, v) - rot * p.normal(u, v)).length() <= 1e-9);
        }

        #[test]
        fn limit_normal_at_a_collapsed_line(p in arb_patch(), u in unit(), side in 0usize..4) {
            // Collapse line v = 0 to its first point, then move it to each side.
            let apex = p.point(0, 0);
            let m = p.degree_u();
            let base = BezierPatch::from_fn(m, p.degree_v(), |i, j| if i == 0 { apex } else { p.point(i, j) });
            // At v = 0 the limit direction is S_uv × S_v.
            let d = base.eval_second_derivatives(u, 0.0);
            let limit = d.duv.cross(d.dv);
            prop_assume!(limit.length() > 1e-2 * d.duv.length() * d.dv.length() && limit.length() > 1e-6);
            let limit = limit.normalize();
            // The same surface re-expressed with the collapsed line at v = 1, u = 0, u = 1;
            // (patch, parameters of the point (u, 0) on it, expected normal).
            let (q, (s, t), expect) = match side {
                0 => (base.clone(), (u, 0.0), limit),
                1 => (base.sub_patch(0.0, 1.0, 1.0, 0.0), (u, 1.0), -limit),
                2 => (base.transposed(), (0.0, u), -limit),
                _ => (base.transposed().sub_patch(1.0, 0.0, 0.0, 1.0), (1.0, u), limit),
            };
            let n = q.normal(s, t);
            prop_assert!((n - expect).length() <= 1e-9, "side {}: {} vs {}", side, n, expect);
            // Continuity with the interior.
            let inward = |x: f64| if x == 0.0 { 1e-7 } else if x == 1.0 { 1.0 - 1e-7 } else { x };
            let near = q.normal(inward(s), inward(t));
            prop_assert!(angle(near, n) <= 1e-3, "side {}: angle {}", side, angle(near, n));
        }

        #[test]
        fn flatness_bounds_the_surface(p in arb_patch(), u in unit(), v in unit()) {
            let (m, n) = (p.degree_u(), p.degree_v());
            let c = [p.point(0, 0), p.point(0, m), p.point(n, 0), p.point(n, m)];
            let bilinear = c[0].lerp(c[1], u).lerp(c[2].lerp(c[3], u), v);
            let f = p.flatness();
            prop_assert!((p.eval(u, v) - bilinear).length() <= f + 4.0 * eval_bound(&p));
            // The a-priori bound from the second differences.
            let (d_uu, d_vv) = p.second_differences();
            let bound = (m * m / 4) as f64 / 2.0 * d_uu + (n * n / 4) as f64 / 2.0 * d_vv;
            prop_assert!(f <= bound * (1.0 + 1e-12) + 1e-12);
            // And its shrinking under one halving in both directions: ≤ bound/4.
            for q in p.split_four(0.5, 0.5) {
                prop_assert!(q.flatness() <= bound / 4.0 * (1.0 + 1e-12) + 1e-12);
            }
        }

        #[test]
        fn elevation_keeps_the_surface(p in arb_patch(), u in unit(), v in unit()) {
            let e = p.elevated_u().unwrap().elevated_v().unwrap();
            prop_assert_eq!((e.degree_u(), e.degree_v()), (p.degree_u() + 1, p.degree_v() + 1));
            prop_assert!((e.eval(u, v) - p.eval(u, v)).length() <= 4.0 * eval_bound(&e));
        }
    }
}
