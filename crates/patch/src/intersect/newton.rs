//! Newton refinement of a ray–patch intersection, S(u, v) = o + t·d, shared by the exact
//! methods.
//!
//! The ray is represented by two planes through it, as in Bézier clipping (Nishita,
//! Sederberg, Kakimoto, SIGGRAPH 1990): with unit normals n₁, n₂ orthogonal to each other and
//! to d, the point S(u, v) lies on the ray's line exactly when
//!
//! ```text
//! f(u, v) = ( n₁·(S(u, v) − o),  n₂·(S(u, v) − o) ) = (0, 0).
//! ```
//!
//! Newton's method solves this 2-D system with the 2×2 Jacobian
//! `J = [n₁·∂S/∂u  n₁·∂S/∂v; n₂·∂S/∂u  n₂·∂S/∂v]`, and t follows from the projection onto d:
//! `t = d·(S − o) / ‖d‖²`. Because n₁ and n₂ are orthonormal, ‖f‖ is the Euclidean distance
//! from S(u, v) to the ray's line, which is what the convergence test measures.

use glam::DVec3;

use crate::{BezierPatch, PatchHit, PatchPoint, Ray, Work};

/// Newton iterations before giving up (counted in [`Work::cap_hits`]). From a start inside
/// the basin, convergence is quadratic and takes 3–6 steps to reach 1e-9 of the patch size;
/// the cap only bounds the work on grazing rays, where the Jacobian is near singular.
pub const MAX_NEWTON_ITERATIONS: u32 = 16;

/// Consecutive iterations without halving the residual after which the iteration is
/// abandoned as a near miss.
const STALL_LIMIT: u32 = 3;

/// The smallest fraction of a Newton step tried by the backtracking line search.
const MIN_DAMPING: f64 = 0.125;

/// How far outside [0, 1]² a converged (u, v) may lie and still count as a hit.
///
/// A ray through an edge shared by two patches converges, in each of them, to a parameter
/// that is on the edge only up to the residual: |δu| ≲ residual / ‖∂S/∂u‖ ≈ 1e-9 at
/// [`crate::DEFAULT_TOLERANCE`] for tangents longer than 1 % of the patch size. Accepting
/// 1e-7 of slack makes both neighbours report the hit (crack-free), at the price of reporting
/// hits up to 1e-7 (in parameter) beyond an open boundary, on the polynomial's smooth
/// extension; the reported (u, v) are clamped to [0, 1].
pub const PARAM_SLACK: f64 = 1e-7;

/// A rectangle of parameters `[u_min, u_max] × [v_min, v_max]` to which a Newton iteration
/// is confined: it is abandoned when an iterate leaves it, and its steps are limited to half
/// the rectangle's larger side. Confining the iteration of a sub-patch to a neighbourhood of
/// the sub-patch makes it find that sub-patch's root (or give up quickly) instead of
/// wandering to a root elsewhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamRegion {
    pub u_min: f64,
    pub u_max: f64,
    pub v_min: f64,
    pub v_max: f64,
}

impl ParamRegion {
    /// [−0.5, 1.5]²: the whole patch with room to wander (the polynomial extends smoothly).
    pub const WHOLE: ParamRegion = ParamRegion {
        u_min: -0.5,
        u_max: 1.5,
        v_min: -0.5,
        v_max: 1.5,
    };

    /// [0, 1]²: the patch itself.
    pub const UNIT: ParamRegion = ParamRegion {
        u_min: 0.0,
        u_max: 1.0,
        v_min: 0.0,
        v_max: 1.0,
    };

    /// `[u0, u1] × [v0, v1]` grown by `margin` times its size on every side.
    pub fn around(u0: f64, u1: f64, v0: f64, v1: f64, margin: f64) -> Self {
        let (du, dv) = (margin * (u1 - u0), margin * (v1 - v0));
        Self {
            u_min: u0 - du,
            u_max: u1 + du,
            v_min: v0 - dv,
            v_max: v1 + dv,
        }
    }

    #[inline]
    pub fn contains(&self, u: f64, v: f64) -> bool {
        u >= self.u_min && u <= self.u_max && v >= self.v_min && v <= self.v_max
    }

    /// The nearest point of the region.
    #[inline]
    pub fn clamp(&self, u: f64, v: f64) -> (f64, f64) {
        (
            u.clamp(self.u_min, self.u_max),
            v.clamp(self.v_min, self.v_max),
        )
    }

    fn max_step(&self) -> f64 {
        0.5 * (self.u_max - self.u_min).max(self.v_max - self.v_min)
    }
}

/// A ray expressed in a frame aligned with it: the two planes through the ray (unit normals
/// `n1`, `n2`, orthogonal to each other and to the direction) and the projection onto the
/// direction. Built once per ray and shared by every patch the ray is tested against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayFrame {
    pub origin: DVec3,
    /// The ray's direction as given (not normalised).
    pub dir: DVec3,
    /// ‖dir‖.
    pub dir_length: f64,
    /// `dir / ‖dir‖²`, so that `t = t_axis·(p − o)`.
    pub t_axis: DVec3,
    pub n1: DVec3,
    pub n2: DVec3,
    pub t_min: f64,
    pub t_max: f64,
    /// max(|oₓ|, |o_y|, |o_z|), used in the rounding bound of the residual.
    pub origin_magnitude: f64,
}

impl RayFrame {
    /// The frame of `ray`; `None` for rays that cannot be traced (see [`Ray::is_valid`]).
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

/// A converged solution of S(u, v) = o + t·d.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonRoot {
    /// Parameters, clamped to [0, 1] (they converged within [`PARAM_SLACK`] of it), except
    /// for the unaccepted roots of [`refine_anywhere`].
    pub u: f64,
    pub v: f64,
    pub t: f64,
    /// S at the converged (unclamped) parameters.
    pub point: DVec3,
    /// ‖f‖: the distance from `point` to the ray's line.
    pub residual: f64,
    /// cos θ = d̂·(∂S/∂u × ∂S/∂v)/‖∂S/∂u × ∂S/∂v‖ at the root: near 0 for grazing rays
    /// (where a second root may lie close by), NaN where the cross product vanishes (poles).
    pub cos_incidence: f64,
    /// ∂S/∂u × ∂S/∂v at `point` (the converged, unclamped parameters) when the root comes
    /// from Newton's last evaluation, so that [`hit_from_root`] need not evaluate the patch
    /// again; `None` makes it evaluate at (u, v).
    pub tangent_cross: Option<DVec3>,
}

/// The tolerances of one patch for [`refine`], computed once per patch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonTolerance {
    /// The absolute residual below which an iterate counts as converged:
    /// `tolerance · diagonal`, but never below the rounding floor of f (else the iteration
    /// could never converge far from the origin).
    pub residual: f64,
    /// Per-axis bound on the rounding error of evaluating S(u, v) by
    /// [`BezierPatch::eval_derivatives`] ([`BezierPatch::eval_error`]): γ_k · max |Pᵢⱼ| per
    /// axis with k = 3(m + n) + 1 + (m + 1)(n + 1) for de Casteljau and the Bernstein sums
    /// (m + n levels of one lerp, three operations, of values bounded by the largest control
    /// point; ≤ 9 operations per basis product and (m + 1)(n + 1) − 1 additions), and the
    /// Taylor form's γ₂₀·36.2·max |Pᵢⱼ| for bicubic patches ([`crate::taylor::point_error`]).
    pub eval_error: DVec3,
    /// γ of the operations in f(u, v) beyond evaluating S: a subtraction and a 3-term dot
    /// product.
    residual_rounding: f64,
    /// The patch's bounding-box diagonal.
    diagonal: f64,
}

impl NewtonTolerance {
    /// Tolerances for `patch` at the relative `tolerance` (see [`crate::DEFAULT_TOLERANCE`]).
    pub fn new(patch: &BezierPatch, tolerance: f64) -> Self {
        let magnitude = patch
            .points()
            .iter()
            .fold(DVec3::ZERO, |m, p| m.max(p.abs()));
        let levels = (patch.degree_u() + patch.degree_v()) as u32;
        let eval_error = patch.eval_error(magnitude);
        let diagonal = patch.bounds().diagonal();
        let tolerance = if tolerance.is_finite() {
            tolerance.max(0.0)
        } else {
            crate::DEFAULT_TOLERANCE
        };
        Self {
            residual: tolerance * diagonal,
            eval_error,
            residual_rounding: crate::gamma(3 * levels + 6),
            diagonal,
        }
    }

    /// The convergence threshold for one ray: the larger of the requested residual and
    /// four times the rounding floor of ‖f‖ (evaluation error plus the error of S − o and of
    /// the dot products, which grows with the ray origin's magnitude).
    #[inline]
    fn threshold(&self, frame: &RayFrame) -> f64 {
        self.convergence_radius(frame.origin_magnitude)
    }

    /// The distance from the surface within which [`refine`] accepts an iterate as a root,
    /// for a ray whose origin has largest coordinate magnitude `origin_magnitude`.
    #[inline]
    pub fn convergence_radius(&self, origin_magnitude: f64) -> f64 {
        let floor = self.eval_error.max_element()
            + self.residual_rounding * (self.eval_error.max_element() + origin_magnitude);
        self.residual.max(4.0 * floor)
    }
}

/// Refines a start (u₀, v₀) to a root of S(u, v) = o + t·d with t ∈ [t_min, t_max] of the
/// frame, iterating within `region`.
///
/// **Convergence:** the iteration stops at the first iterate with ‖f‖ ≤ the tolerance's
/// residual threshold (tolerance · patch diagonal, or the rounding floor if larger); the hit
/// point is then within that distance of the ray's line, exactly on the surface up to
/// evaluation rounding. At most [`MAX_NEWTON_ITERATIONS`] iterations (a cap hit is counted).
/// Steps are limited to half the region's size (near a silhouette the Jacobian is near
/// singular and a full step would jump far away); the iteration is abandoned when (u, v)
/// leaves the region or becomes non-finite.
///
/// **Acceptance:** the converged (u, v) must lie in [0, 1]² up to [`PARAM_SLACK`] (then
/// clamped), and t in the frame's interval.
///
/// **Singular Jacobian** (a collapsed boundary line, as at the teapot's poles, or a ray
/// tangent to the surface): the step is the damped least-squares step (Levenberg–Marquardt
/// with a tiny damping), which stays finite; at a pole, f ≈ v·a(u) and the step goes
/// straight to v = 0, where the residual vanishes.
pub fn refine(
    patch: &BezierPatch,
    frame: &RayFrame,
    tolerance: &NewtonTolerance,
    start: (f64, f64),
    region: &ParamRegion,
    work: &mut Work,
) -> Option<NewtonRoot> {
    refine_deflated(patch, frame, tolerance, start, region, None, work)
        .ok()?
        .accepted(frame)
}

/// [`refine`] without its acceptance: the root the iteration converged to wherever it lies
/// on the ray's line and on the patch's extension (u, v not clamped), so that a caller can
/// tell "no root here" from "a root, but outside the patch or the interval";
/// [`NewtonRoot::accepted`] applies the test `refine` would have. Without a root, the error
/// is f at the last iterate (the best one by the line search), (n₁·w, n₂·w) with w from the
/// ray's line to the surface point, when there was a finite one: the direction in which the
/// surface came closest to the ray.
pub fn refine_anywhere(
    patch: &BezierPatch,
    frame: &RayFrame,
    tolerance: &NewtonTolerance,
    start: (f64, f64),
    region: &ParamRegion,
    work: &mut Work,
) -> Result<NewtonRoot, Option<(f64, f64)>> {
    refine_deflated(patch, frame, tolerance, start, region, None, work)
}

/// [`refine`] for a second root near a known root q: Newton on the deflated function
/// g(x) = f(x)/‖x − q‖, whose Jacobian is J − f·rᵀ/‖r‖² (r = x − q, up to the factor
/// 1/‖r‖ that does not change the step), so that the iteration is repelled from q instead of
/// falling back into it (deflation; Wilkinson, *Rounding Errors in Algebraic Processes*,
/// 1963; Brown and Gearhart, Numer. Math. 1971). Convergence and acceptance are those of
/// [`refine`] on f itself.
pub fn refine_twin(
    patch: &BezierPatch,
    frame: &RayFrame,
    tolerance: &NewtonTolerance,
    known: &NewtonRoot,
    start: (f64, f64),
    region: &ParamRegion,
    work: &mut Work,
) -> Option<NewtonRoot> {
    let q = (known.u, known.v);
    refine_deflated(patch, frame, tolerance, start, region, Some(q), work)
        .ok()?
        .accepted(frame)
}

/// Newton from `(u0, v0)`, on f or, with `deflate`, on f deflated at that root; without a
/// root, the error is f at the last iterate, as [`refine_anywhere`] reports it.
#[inline(always)]
fn refine_deflated(
    patch: &BezierPatch,
    frame: &RayFrame,
    tolerance: &NewtonTolerance,
    (u0, v0): (f64, f64),
    region: &ParamRegion,
    deflate: Option<(f64, f64)>,
    work: &mut Work,
) -> Result<NewtonRoot, Option<(f64, f64)>> {
    let threshold = tolerance.threshold(frame);
    let max_step = region.max_step();
    // Every evaluation of S counts as one iteration.
    let first = work.newton_iterations;
    let evaluate = |u: f64, v: f64, work: &mut Work| {
        work.newton_iterations += 1;
        Residual::at(patch, frame, u, v)
    };
    // The line search and the stall test measure ‖f‖, or ‖f‖/‖x − q‖ when deflating,
    // compared squared (no square root or hypot per iteration).
    let merit2 = |r: &Residual, u: f64, v: f64| match deflate {
        Some((qu, qv)) => r.norm2 / ((u - qu) * (u - qu) + (v - qv) * (v - qv)),
        None => r.norm2,
    };
    let threshold2 = threshold * threshold;
    let (mut u, mut v) = region.clamp(u0, v0);
    let mut current = evaluate(u, v, work).ok_or(None)?;
    // f at the last iterate, the error when no root is found.
    let mut nearest = Some((current.f1, current.f2));
    // The squared merit of `current`, kept rather than recomputed.
    let mut current_merit2 = merit2(&current, u, v);
    let mut stalled = 0;
    loop {
        if current.norm2 <= threshold2 {
            let n = current.d.du.cross(current.d.dv);
            return Ok(NewtonRoot {
                u,
                v,
                t: frame.t_axis.dot(current.d.point - frame.origin),
                point: current.d.point,
                residual: current.norm2.sqrt(),
                cos_incidence: n.dot(frame.t_axis) * frame.dir_length / n.length(),
                tangent_cross: Some(n),
            });
        }
        if work.newton_iterations - first >= MAX_NEWTON_ITERATIONS as u64 {
            work.cap_hits += 1;
            return Err(nearest);
        }
        // J = [a b; c e]
        let d = &current.d;
        let mut a = frame.n1.dot(d.du);
        let mut b = frame.n1.dot(d.dv);
        let mut c = frame.n2.dot(d.du);
        let mut e = frame.n2.dot(d.dv);
        if let Some((qu, qv)) = deflate {
            let (ru, rv) = (u - qu, v - qv);
            let r2 = ru * ru + rv * rv;
            if r2 > 0.0 {
                a -= current.f1 * ru / r2;
                b -= current.f1 * rv / r2;
                c -= current.f2 * ru / r2;
                e -= current.f2 * rv / r2;
            }
        }
        let (mut du, mut dv) = solve_2x2(a, b, c, e, -current.f1, -current.f2).ok_or(nearest)?;
        // Tested per component first: the common short step skips the maximum (whose NaN
        // handling costs more than the two compares).
        if du.abs() > max_step || dv.abs() > max_step {
            let step = du.abs().max(dv.abs());
            du *= max_step / step;
            dv *= max_step / step;
        }
        // Backtracking: near a fold (where the ray grazes the surface) the full step can
        // overshoot to the far side of the fold; halve it until the residual decreases.
        let mut lambda = 1.0;
        let (next_u, next_v, next, next_merit2) = loop {
            let (cu, cv) = region.clamp(u + lambda * du, v + lambda * dv);
            let candidate = evaluate(cu, cv, work).ok_or(nearest)?;
            let candidate_merit2 = merit2(&candidate, cu, cv);
            if candidate_merit2 < current_merit2 {
                break (cu, cv, candidate, candidate_merit2);
            }
            lambda *= 0.5;
            if lambda < MIN_DAMPING
                || work.newton_iterations - first >= MAX_NEWTON_ITERATIONS as u64
            {
                // No descent along the Newton direction: a minimum of ‖f‖ above zero, i.e.
                // a near miss.
                return Err(nearest);
            }
        };
        // Near a simple root the residual falls quadratically; failing to halve it three
        // times running means a near miss, not a root.
        if next_merit2 > 0.25 * current_merit2 {
            stalled += 1;
            if stalled == STALL_LIMIT {
                return Err(nearest);
            }
        } else {
            stalled = 0;
        }
        (u, v, current, current_merit2) = (next_u, next_v, next, next_merit2);
        nearest = Some((current.f1, current.f2));
    }
}

/// Where to look for a second root near a grazing root: the ray crosses a fold of the
/// surface (a silhouette seen along the ray), and a nearer root may sit on the fold's other
/// side, where Newton from most starts does not go.
///
/// Along the direction w of the smallest singular value of J (across the fold), the
/// quadratic model f(q + s·w) ≈ s·Jw + ½s²·Hw, with Hw = (n₁·∂²S/∂w², n₂·∂²S/∂w²), has its
/// second zero at s = −2 (Jw·Hw)/‖Hw‖² (exactly when Jw ∥ Hw, the least-squares zero
/// otherwise). Returns q + s·w with the model's ray parameter there,
/// t(s) = t_q + s·d̃·∂S/∂w + ½s²·d̃·∂²S/∂w² (d̃ = d/‖d‖², the frame's `t_axis`), which tells
/// whether the twin lies before the root or behind it; `None` where the model is degenerate.
pub fn twin_start(patch: &BezierPatch, frame: &RayFrame, root: &NewtonRoot) -> Option<TwinStart> {
    let d = patch.eval_second_derivatives(root.u, root.v);
    let ju = (frame.n1.dot(d.du), frame.n2.dot(d.du));
    let jv = (frame.n1.dot(d.dv), frame.n2.dot(d.dv));
    // JᵀJ = [a b; b c]; its smaller eigenvalue's eigenvector is w.
    let a = ju.0 * ju.0 + ju.1 * ju.1;
    let b = ju.0 * jv.0 + ju.1 * jv.1;
    let c = jv.0 * jv.0 + jv.1 * jv.1;
    let lambda = 0.5 * (a + c) - (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (w1, w2) = ((b, lambda - a), (lambda - c, b));
    let (wu, wv) = if w1.0.hypot(w1.1) >= w2.0.hypot(w2.1) {
        w1
    } else {
        w2
    };
    let len = wu.hypot(wv);
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    let (wu, wv) = (wu / len, wv / len);
    let jw = (ju.0 * wu + jv.0 * wv, ju.1 * wu + jv.1 * wv);
    let sww = wu * wu * d.duu + 2.0 * wu * wv * d.duv + wv * wv * d.dvv;
    let hw = (frame.n1.dot(sww), frame.n2.dot(sww));
    let h2 = hw.0 * hw.0 + hw.1 * hw.1;
    let s = -2.0 * (jw.0 * hw.0 + jw.1 * hw.1) / h2;
    let sw = wu * d.du + wv * d.dv;
    let t = root.t + s * frame.t_axis.dot(sw) + 0.5 * s * s * frame.t_axis.dot(sww);
    (s.is_finite() && t.is_finite()).then_some(TwinStart {
        u: root.u + s * wu,
        v: root.v + s * wv,
        t,
    })
}

/// The start of [`twin_start`]: parameters and the quadratic model's ray parameter there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwinStart {
    pub u: f64,
    pub v: f64,
    /// The model's t at (u, v): an estimate of the twin's t.
    pub t: f64,
}

/// f(u, v) with the derivatives it came from.
struct Residual {
    d: PatchPoint,
    f1: f64,
    f2: f64,
    /// ‖f‖².
    norm2: f64,
}

impl Residual {
    #[inline]
    fn at(patch: &BezierPatch, frame: &RayFrame, u: f64, v: f64) -> Option<Self> {
        let d = patch.eval_derivatives(u, v);
        let w = d.point - frame.origin;
        let f1 = frame.n1.dot(w);
        let f2 = frame.n2.dot(w);
        let norm2 = f1 * f1 + f2 * f2;
        // A sum of squares is ≥ 0 or NaN: finite exactly when below ∞ (one compare). (It
        // overflows for ‖f‖ beyond ~1e154, far outside any scene.)
        (norm2 < f64::INFINITY).then_some(Self { d, f1, f2, norm2 })
    }
}

impl NewtonRoot {
    /// The root if [`refine`] accepts it: (u, v) in [0, 1]² up to [`PARAM_SLACK`] (then
    /// clamped) and t in the frame's interval.
    pub fn accepted(self, frame: &RayFrame) -> Option<NewtonRoot> {
        let inside = |x: f64| (-PARAM_SLACK..=1.0 + PARAM_SLACK).contains(&x);
        let in_interval = self.t >= frame.t_min && self.t <= frame.t_max;
        if !(inside(self.u) && inside(self.v) && in_interval) {
            return None;
        }
        Some(NewtonRoot {
            u: self.u.clamp(0.0, 1.0),
            v: self.v.clamp(0.0, 1.0),
            ..self
        })
    }
}

/// Solves `[a b; c e]·x = (p, q)`. Where the matrix is near singular (|det| below 1e-12 of
/// its squared norm, i.e. a condition number beyond ~1e12 where the Newton step is mostly
/// rounding), returns the damped least-squares step `(JᵀJ + λI)⁻¹ Jᵀ r` with λ = 1e-12·‖J‖²,
/// which is finite and close to the minimum-norm solution. `None` if J is zero.
fn solve_2x2(a: f64, b: f64, c: f64, e: f64, p: f64, q: f64) -> Option<(f64, f64)> {
    let norm2 = a * a + b * b + c * c + e * e;
    let det = a * e - b * c;
    // Holds only for 0 < norm2 < ∞ (false for NaN and ∞; norm2 = 0 means every square
    // rounded to 0, and then so did the products in det), so the common case needs no test of
    // norm2 first.
    if det.abs() > 1e-12 * norm2 {
        return Some(((e * p - b * q) / det, (a * q - c * p) / det));
    }
    // A sum of squares is ≥ 0 or NaN: finite and positive exactly when in (0, ∞).
    if !(norm2 > 0.0 && norm2 < f64::INFINITY) {
        return None;
    }
    // Normal equations: M = JᵀJ + λI, g = Jᵀr.
    let lambda = 1e-12 * norm2;
    let m00 = a * a + c * c + lambda;
    let m01 = a * b + c * e;
    let m11 = b * b + e * e + lambda;
    let g0 = a * p + c * q;
    let g1 = b * p + e * q;
    let det_m = m00 * m11 - m01 * m01;
    if det_m.is_nan() || det_m <= 0.0 {
        return None;
    }
    Some(((m11 * g0 - m01 * g1) / det_m, (m00 * g1 - m01 * g0) / det_m))
}

/// The unit normal at a root: ∂S/∂u × ∂S/∂v (the root's [`NewtonRoot::tangent_cross`], else
/// by [`BezierPatch::eval_derivatives`] at (u, v)) where it is well above rounding (the
/// threshold of [`BezierPatch::normal`]: 64ε·diagonal²), else [`BezierPatch::normal`], which
/// takes the limit from the interior (poles). The cross product of Newton's last iterate is
/// taken at the unclamped parameters, at most [`PARAM_SLACK`] from (u, v): the same normal
/// up to ~1e-7 of its turn across the patch, and the normal at the reported point.
fn normal_at_root(patch: &BezierPatch, tolerance: &NewtonTolerance, root: &NewtonRoot) -> DVec3 {
    let n = root.tangent_cross.unwrap_or_else(|| {
        let d = patch.eval_derivatives(root.u, root.v);
        d.du.cross(d.dv)
    });
    let len = n.length();
    let tiny = 64.0 * f64::EPSILON * tolerance.diagonal * tolerance.diagonal;
    if len > tiny && len.is_finite() {
        n / len
    } else {
        patch.normal(root.u, root.v)
    }
}

/// The hit record of a root on `patch`: the normal from [`BezierPatch::normal`] (finite at
/// degenerate poles), and the error bound per axis
/// `residual + 2 · convergence radius + evaluation rounding`.
///
/// Why the convergence radius: the exact methods stop once the ray passes within
/// [`NewtonTolerance::convergence_radius`] of the surface, so a reported root may be that far
/// from the ray's true intersection, and — what matters for secondary rays — a ray starting
/// within that radius of its own surface can converge back onto it at t ≈ 0 (measured in the
/// renderer: thousands of self-hits on the teapot before this term). The radius is taken for
/// an origin at the hit point (where secondary rays start), and doubled so that an origin
/// offset by the error along an axis-aligned normal (|n|₁ = 1) still lies a full radius
/// outside that tube.
pub fn hit_from_root(
    patch: &BezierPatch,
    tolerance: &NewtonTolerance,
    root: &NewtonRoot,
) -> PatchHit {
    PatchHit {
        t: root.t,
        u: root.u,
        v: root.v,
        point: root.point,
        normal: normal_at_root(patch, tolerance, root),
        error: DVec3::splat(
            root.residual + 2.0 * tolerance.convergence_radius(root.point.abs().max_element()),
        ) + tolerance.eval_error,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane_patch() -> BezierPatch {
        // The unit square in z = 0, bicubic, u along x, v along y.
        BezierPatch::from_fn(3, 3, |i, j| DVec3::new(j as f64 / 3.0, i as f64 / 3.0, 0.0))
    }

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
    fn plane_root_is_exact() {
        let patch = plane_patch();
        let tol = NewtonTolerance::new(&patch, 1e-12);
        let ray = Ray::new(DVec3::new(0.25, 0.75, 2.0), DVec3::new(0.0, 0.0, -2.0));
        let frame = RayFrame::new(&ray).unwrap();
        let mut work = Work::default();
        let root = refine(
            &patch,
            &frame,
            &tol,
            (0.5, 0.5),
            &ParamRegion::WHOLE,
            &mut work,
        )
        .unwrap();
        assert!((root.u - 0.25).abs() < 1e-12 && (root.v - 0.75).abs() < 1e-12);
        // t is in units of ‖d‖ = 2.
        assert!((root.t - 1.0).abs() < 1e-12);
        let hit = hit_from_root(&patch, &tol, &root);
        assert!((hit.normal - DVec3::Z).length() < 1e-12);
        // The bound covers twice the convergence radius tolerance · diagonal (√2 here) and
        // little more: the residual is ~0 on a plane, and the evaluation's rounding bound
        // (the Taylor form's, 8e-14 for coordinates ≤ 1) is all the rest.
        let radius = 1e-12 * 2f64.sqrt();
        assert!(hit.error.min_element() >= 2.0 * radius, "{:?}", hit.error);
        assert!(
            hit.error.max_element() < 2.0 * radius + tol.eval_error.max_element() + 1e-14,
            "{:?}",
            hit.error
        );
    }

    #[test]
    fn rejects_outside_domain_and_interval() {
        let patch = plane_patch();
        let tol = NewtonTolerance::new(&patch, 1e-12);
        let mut work = Work::default();
        let outside = Ray::new(DVec3::new(1.2, 0.5, 1.0), -DVec3::Z);
        let frame = RayFrame::new(&outside).unwrap();
        assert!(
            refine(
                &patch,
                &frame,
                &tol,
                (0.5, 0.5),
                &ParamRegion::WHOLE,
                &mut work
            )
            .is_none()
        );
        let short = Ray::new(DVec3::new(0.5, 0.5, 1.0), -DVec3::Z).with_interval(0.0, 0.5);
        let frame = RayFrame::new(&short).unwrap();
        assert!(
            refine(
                &patch,
                &frame,
                &tol,
                (0.5, 0.5),
                &ParamRegion::WHOLE,
                &mut work
            )
            .is_none()
        );
    }

    #[test]
    fn degenerate_pole_converges_without_nan() {
        // A cap: the first line collapsed to the apex (0, 0, 1), like the teapot's lid top.
        let patch = BezierPatch::from_fn(3, 3, |i, j| {
            // Horizontal tangent plane at the apex (the second line at the apex height),
            // as at the teapot's lid.
            let r = i as f64 / 3.0;
            let angle = j as f64 / 3.0 * std::f64::consts::FRAC_PI_2;
            let z = [1.0, 1.0, 0.8, 0.5][i];
            DVec3::new(r * angle.cos(), r * angle.sin(), z)
        });
        let tol = NewtonTolerance::new(&patch, 1e-9);
        let ray = Ray::new(DVec3::new(0.0, 0.0, 5.0), -DVec3::Z);
        let frame = RayFrame::new(&ray).unwrap();
        for (u0, v0) in [(0.5, 0.5), (0.1, 0.05), (0.9, 0.0), (0.0, 0.0)] {
            let mut work = Work::default();
            let root = refine(
                &patch,
                &frame,
                &tol,
                (u0, v0),
                &ParamRegion::WHOLE,
                &mut work,
            )
            .unwrap();
            assert!((root.t - 4.0).abs() < 1e-8, "t = {}", root.t);
            let hit = hit_from_root(&patch, &tol, &root);
            assert!(hit.normal.is_finite());
            // u runs counter-clockwise around the axis and v outwards, so
            // ∂S/∂u × ∂S/∂v points down the axis.
            assert!(hit.normal.z < -0.999, "normal {:?}", hit.normal);
        }
    }

    /// The solve's fast path does not test ‖J‖² ∈ (0, ∞) first: Jacobians whose squares
    /// underflow, or with an infinite or NaN entry, still give `None`; squares just above the
    /// underflow are solved.
    #[test]
    fn solve_rejects_underflowing_and_non_finite_jacobians() {
        assert!(solve_2x2(1e-170, 0.0, 0.0, 1e-170, 1.0, 1.0).is_none());
        assert!(solve_2x2(1e-170, 1e-170, -1e-170, 1e-170, 1.0, 1.0).is_none());
        assert!(solve_2x2(f64::INFINITY, 0.0, 0.0, 1.0, 1.0, 1.0).is_none());
        assert!(solve_2x2(1.0, f64::NAN, 0.0, 1.0, 1.0, 1.0).is_none());
        let (x, y) = solve_2x2(1e-150, 0.0, 0.0, 1e-150, 1e-150, 2e-150).unwrap();
        assert!(
            (x - 1.0).abs() < 1e-15 && (y - 2.0).abs() < 1e-15,
            "{x} {y}"
        );
    }

    #[test]
    fn singular_solve_is_finite() {
        assert!(solve_2x2(0.0, 0.0, 0.0, 0.0, 1.0, 1.0).is_none());
        let (x, y) = solve_2x2(1.0, 1.0, 1.0, 1.0, 2.0, 2.0).unwrap();
        assert!((x - 1.0).abs() < 1e-9 && (y - 1.0).abs() < 1e-9);
    }

    /// The normal of a hit comes from Newton's last evaluation: the same as evaluating the
    /// patch again at the root, bit for bit inside the patch (where (u, v) are not clamped),
    /// not the normal of an earlier iterate (which would differ by the last step, ~1e-6).
    #[test]
    fn hit_normal_is_that_of_the_last_iterate() {
        let patch = BezierPatch::from_fn(3, 3, |i, j| {
            let (x, y) = (j as f64 / 3.0, i as f64 / 3.0);
            DVec3::new(x, y, 1.0 - (x * x + 2.0 * y * y) / 2.0 + 0.3 * x * y)
        });
        let tol = NewtonTolerance::new(&patch, 1e-9);
        let mut rng = crate::test_util::Rng::new(5);
        let mut checked = 0;
        for _ in 0..200 {
            let (u, v) = (rng.next_f64(), rng.next_f64());
            let target = patch.eval(u, v);
            let origin = target + DVec3::new(0.5, -0.3, 2.0) + 0.2 * rng.unit_vector();
            let frame = RayFrame::new(&Ray::new(origin, target - origin)).unwrap();
            let mut work = Work::default();
            let start = ((u + 0.05).min(1.0), (v - 0.05).max(0.0));
            let region = ParamRegion::WHOLE;
            let Ok(root) = refine_anywhere(&patch, &frame, &tol, start, &region, &mut work) else {
                continue;
            };
            assert!(root.tangent_cross.is_some());
            let evaluated = NewtonRoot {
                tangent_cross: None,
                ..root
            };
            let (a, b) = (
                hit_from_root(&patch, &tol, &root),
                hit_from_root(&patch, &tol, &evaluated),
            );
            // Unclamped parameters inside the patch: the same evaluation.
            if (0.0..=1.0).contains(&root.u) && (0.0..=1.0).contains(&root.v) {
                assert_eq!(a, b);
                checked += 1;
            }
        }
        assert!(checked > 150, "only {checked} roots");
    }

    /// A ray skimming the bottom of the bowl z = x² + y² at height h meets it at
    /// x = ±√h; from either root, the twin model (exact here: the bowl is quadratic along
    /// the fold direction) starts at the other root and predicts its t, so that the caller
    /// can tell a twin in front of the root from one behind it.
    #[test]
    fn twin_model_predicts_the_other_root_and_its_t() {
        // Degree 2: x = 2u − 1 and x² have control values (−1, 0, 1) and (1, −1, 1).
        let (x, square) = ([-1.0, 0.0, 1.0], [1.0, -1.0, 1.0]);
        let bowl = BezierPatch::from_fn(2, 2, |i, j| DVec3::new(x[j], x[i], square[j] + square[i]));
        let tol = NewtonTolerance::new(&bowl, 1e-12);
        let h = 0.01f64;
        let ray = Ray::new(DVec3::new(-2.0, 0.0, h), DVec3::X);
        let frame = RayFrame::new(&ray).unwrap();
        let (front, back) = (2.0 - h.sqrt(), 2.0 + h.sqrt());
        let mut work = Work::default();
        for (start_x, t, twin_t) in [(-0.12, front, back), (0.12, back, front)] {
            let start = ((start_x + 1.0) / 2.0, 0.5);
            let region = ParamRegion::WHOLE;
            let root = refine(&bowl, &frame, &tol, start, &region, &mut work).unwrap();
            assert!((root.t - t).abs() < 1e-9, "{root:?}");
            let twin = twin_start(&bowl, &frame, &root).unwrap();
            assert!((twin.t - twin_t).abs() < 1e-9, "{twin:?}");
            assert!(
                (2.0 * twin.u - 1.0 - (twin_t - 2.0)).abs() < 1e-9,
                "{twin:?}"
            );
            assert!((twin.v - 0.5).abs() < 1e-12, "{twin:?}");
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
