//! Ray–patch intersection by Bézier clipping.
//!
//! After Nishita, Sederberg, Kakimoto, "Ray tracing trimmed rational surface patches",
//! SIGGRAPH 1990, with the robustness measures discussed by Efremov, Havran, Seidel, "Robust
//! and numerically stable Bézier clipping method for ray tracing NURBS surfaces", SCCG 2005.
//!
//! The ray is the intersection of two orthogonal planes through it (the ray-aligned frame of
//! [`super::newton::RayFrame`]). Projecting the control points onto the planes' normals gives
//! the *distance patch* D(u, v) = Σᵢ Σⱼ Bᵢⁿ(v) Bⱼᵐ(u) dᵢⱼ with dᵢⱼ ∈ ℝ²; the ray meets the
//! surface exactly where D(u, v) = 0. A third coordinate, t = d·(P − o)/‖d‖², rides along so
//! that regions beyond the closest hit found so far can be discarded.
//!
//! One *clip* in u: take the line L through the origin parallel to the patch's iso-u edges
//! (D(0, 1) − D(0, 0)) + (D(1, 1) − D(1, 0)), and the signed distances eᵢⱼ of the control
//! points to L. The explicit patch (u, e(u, v)) has control points (j/m, eᵢⱼ), so its
//! zeros lie in the part of the u axis covered by the convex hull of those points; the
//! parameter interval is cut down to it (de Casteljau, in place). Clips alternate between u
//! and v. When a clip keeps more than 80 % of its interval in both directions (several roots,
//! or a ray tangent to the surface) the region is split in half along its longer side; the
//! half nearer along the ray is pursued first and the other is pushed on a small fixed-size
//! stack. A region whose ray-frame box has shrunk below [`NEWTON_START`] of the patch is
//! finished by Newton's method on the original patch ([`super::newton::refine`]); a region
//! below the tolerance is accepted even if Newton fails there.
//!
//! **Early handover.** A region on which the distance patch provably vanishes at most once
//! (the cones of its two partial derivatives hold no parallel pair: Sederberg, Meyers, "Loop
//! detection in surface patch intersections", CAGD 1988) is handed to Newton
//! at once, whatever its size, started where the affine model of D through the region's
//! corners vanishes (skipped when that lies well outside the region: most likely a miss,
//! which a clip rejects more cheaply); if Newton converges inside the region, that root is the
//! region's only one and the region is done, otherwise clipping goes on as before. Most
//! transversal hits on small patches (such as the renderer's 64 pieces per teapot patch) then
//! take no clip at all: on the 256×192 view of `scenes/bench-teapot.toml` the render loop
//! went from 5 606 to 3 185 instructions per camera ray (callgrind), and the accuracy
//! battery's errors fell (teapot p99.9 7.6e-10 → 1.1e-11, see [`EARLY_POLISH`]).
//!
//! **Pretest.** Before the whole net is projected, the four corners are (see [`Pretest`]):
//! the patch lies within its precomputed flatness of the corners' hull, so a ray outside
//! that hull's box or beyond one of its edges (grown by the flatness) misses, and a cone
//! test on precomputed bounds of the net's differences proves a single root for most rays,
//! which then go to Newton from the same affine start as the early handover below. On the
//! 1024×768 bench view, of the 426 000 pieces the renderer's rays visit, the box of the
//! whole projected net rejected 49 000, and 111 000 more misses took clips; with the
//! pretest the render loop went from 2 989 to 2 332 instructions per camera ray (256×192,
//! callgrind), with bit-identical hits.
//!
//! **Rounding.** The hull test is made conservative: every distance is widened by a bound
//! on its rounding error (projection: γ₆·‖P − o‖; each de Casteljau restriction in place:
//! γ₆ₖ times the largest distance, for a curve of degree k, accumulated over the clips of
//! the region), and every clipped interval is widened by [`PARAM_PAD`] (the rounding of the
//! hull–axis crossing). So a root is never clipped away, in particular not a root on an edge
//! shared with a neighbouring patch, which keeps closed models watertight.
//!
//! **Accuracy** (tests/accuracy.rs, 100 000 random rays per model against the f64 oracle):
//! relative t error median ≤ 1.4e-13, 99.9th percentile ≤ 1.4e-11, max ≤ 1.5e-10 on the
//! teapot, teacup and teaspoon, no hit/miss disagreement; zero misses from inside the closed
//! blob.
//!
//! **Work.** No allocation per ray for patches of up to 64 control points (degree 7 × 7):
//! the nets live in stack arrays filled by the projection, the region stack is created only
//! on the first split; larger patches reuse a per-thread buffer. Each call does at most [`MAX_CLIP_ITERATIONS`]
//! clips; a call that stops at the cap, or drops a region because the stack is full, counts
//! one [`Work::cap_hits`] (a possible miss on a grazing ray).

use std::cell::RefCell;

use glam::{DVec2, DVec3};

use super::LeavingPoint;
use super::newton::{self, NewtonRoot, NewtonTolerance, ParamRegion, RayFrame};
use crate::{Aabb, BezierPatch, PatchHit, PatchIntersector, Ray, Work, gamma};

/// A clip that keeps more than this fraction of its interval has *stalled* (Nishita et al.
/// split when a clip removes less than about 20 %).
pub const STALL_FRACTION: f64 = 0.8;

/// The most clips one call may do. On the tea set's accuracy battery a ray takes about 5
/// clips over all the patches it meets (quadratic convergence near a transversal root, and
/// most regions handed to Newton early), and no call of the battery
/// reaches the cap; a ray tangent to the surface converges only linearly (each halving costs
/// a split and a few clips), and a ray lying in a flat patch has a whole curve of roots; the
/// cap bounds both.
pub const MAX_CLIP_ITERATIONS: u64 = 256;

/// Pending regions. The stack deepens by one per split along one descent; reaching the
/// tolerance 1e-9 by halving alone takes ~2·30 splits, but every pushed half that lies beyond
/// the current closest hit is discarded when popped, and clipping, not halving, does nearly
/// all the shrinking.
const STACK_CAPACITY: usize = 32;

/// Size of a region (largest extent of its ray-frame box, relative to the patch diagonal)
/// below which Newton is tried from its centre. A region this small holds the root it
/// converges to up to 1e-6 of the patch size, so a second, nearer root in the same region
/// (only possible for a ray within 1e-6 of a silhouette) costs at most that in t.
pub const NEWTON_START: f64 = 1e-6;

/// The residual Newton must reach after an early handover, relative to the requested one.
/// A region finished at [`NEWTON_START`] starts Newton within 1e-6 of the root, and the first
/// step lands within about (1e-6)² of the patch size, a thousandth of the tolerance 1e-9; an
/// early handover starts far from the root and would stop at the first iterate below the
/// tolerance, so it is asked for that thousandth (about one more step at quadratic
/// convergence) to keep its roots as accurate. The handover at [`NEWTON_START`] asks the
/// same (it nearly always gets there in its first step anyway). Newton's threshold never
/// goes below four times the rounding floor, so this stays reachable.
pub const EARLY_POLISH: f64 = 1e-3;

/// Padding of each clipped parameter interval (in the region's local [0, 1]): the hull–axis
/// crossing x = xⱼ + (xₖ − xⱼ)·s/(s − r) is computed with a relative error of about 4ε;
/// sixteen ulps cover it with room to spare.
pub const PARAM_PAD: f64 = 16.0 * f64::EPSILON;

/// Points held on the stack per net; larger patches use [`SCRATCH`].
const INLINE_POINTS: usize = 64;

thread_local! {
    /// Working nets for patches with more than [`INLINE_POINTS`] control points, reused
    /// between calls so that a ray allocates only the first time a thread meets such a patch.
    static SCRATCH: RefCell<Vec<DVec3>> = const { RefCell::new(Vec::new()) };
}

/// One patch prepared for Bézier clipping.
#[derive(Clone, Debug)]
pub struct ClippingIntersector {
    patch: BezierPatch,
    tolerance: NewtonTolerance,
    bounds: Aabb,
    diagonal: f64,
    /// Ray-independent data of the tests made before the net is projected.
    pretest: Pretest,
}

/// What [`ClippingIntersector::intersect_in_frame`] tests before projecting the whole net:
/// a bound of the patch by its corners, and a cone test for a single root.
///
/// **Corner bound.** Every control point lies within `flatness` (Euclidean) of the bilinear
/// interpolation of the four corners at its grid position (i/n, j/m), and those interpolants
/// are convex combinations of the corners; so the patch, inside the convex hull of its
/// control points, lies within `flatness` of the corners' hull. Projected into the ray frame
/// (1-Lipschitz), the ray can meet it only if the origin lies in the box of the four
/// projected corners grown by `flatness` (and t by `flatness / ‖d‖`), plus the projection's
/// rounding.
///
/// **Single-root cone.** The test of [`single_root`] in three dimensions: the differences of
/// consecutive control points along u lie in the ball of centre ā, radius r_a around their
/// box (along v: b̄, r_b), and the projection Π into the ray's plane gives
/// det(Πa, Πb) = d̂·(a × b), so |det(Πa, Πb)| ≥ |d̂·(ā × b̄)| − (r_a‖b̄‖ + r_b‖ā‖ + r_a·r_b)
/// for every a, b of the balls: where that is positive for the ray's direction the distance
/// patch vanishes at most once. It is weaker than the projected test (the balls hold the
/// differences' spread along the ray too) but costs one dot product per ray; where it
/// fails, the projected test decides as before.
#[derive(Clone, Copy, Debug)]
struct Pretest {
    /// Bound on ‖Pᵢⱼ − bilinear(corners)(j/m, i/n)‖, rounded up.
    flatness: f64,
    /// `None` where there is no cone (a degree 0 direction) or it is not finite.
    cone: Option<SingleRootCone>,
}

impl Pretest {
    fn new(patch: &BezierPatch) -> Self {
        let (m, n) = (patch.degree_u(), patch.degree_v());
        let w = m + 1;
        let points = patch.points();
        // The largest ‖P‖, for the rounding of everything computed from the points.
        let magnitude = points.iter().map(|p| p.length()).fold(0.0, f64::max);
        // BezierPatch::flatness is the largest distance to the corners' bilinear
        // interpolation. Its rounding: the grid position (1 ulp), three lerps (3 operations
        // each) of values bounded by `magnitude`, the difference and the norm; γ₁₆ of the
        // magnitude covers them with room to spare.
        let flatness = patch.flatness() * (1.0 + gamma(4)) + gamma(16) * magnitude;

        let mut cone = None;
        if m > 0 && n > 0 {
            let u_diffs = (0..=n)
                .flat_map(|i| (0..m).map(move |j| points[i * w + j + 1] - points[i * w + j]));
            let v_diffs = (0..n)
                .flat_map(|i| (0..=m).map(move |j| points[(i + 1) * w + j] - points[i * w + j]));
            let centre = |diffs: &mut dyn Iterator<Item = DVec3>| {
                let (lo, hi) = diffs.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), d| {
                    (l.min(d), h.max(d))
                });
                0.5 * (lo + hi)
            };
            let a = centre(&mut u_diffs.clone());
            let b = centre(&mut v_diffs.clone());
            // The piece's frame: along ā, across it in the tangent plane, and the normal.
            let normal = a.cross(b).normalize();
            let along = a.normalize();
            let axes = [along, normal.cross(along), normal];
            // Half-extents of the differences around their centre in that frame. The
            // differences are rounded by ε of the points' magnitude each, the frame is
            // orthonormal up to a few ulps, and the extents are rounded by a few ulps of the
            // differences' size.
            let extents = |diffs: &mut dyn Iterator<Item = DVec3>, centre: DVec3| {
                let (h, size) = diffs.fold((DVec3::ZERO, 0.0f64), |(h, size), d| {
                    let e = d - centre;
                    let local = DVec3::new(axes[0].dot(e), axes[1].dot(e), axes[2].dot(e)).abs();
                    (h.max(local), size.max(e.length()))
                });
                h + DVec3::splat(2.0 * gamma(2) * magnitude + gamma(8) * (size + centre.length()))
            };
            let a_extent = extents(&mut u_diffs.clone(), a);
            let b_extent = extents(&mut v_diffs.clone(), b);
            let c = SingleRootCone::new(a, b, axes, a_extent, b_extent);
            if a.is_finite()
                && b.is_finite()
                && axes.iter().all(|e| e.is_finite())
                && a_extent.is_finite()
                && b_extent.is_finite()
            {
                cone = Some(c);
            }
        }
        Self { flatness, cone }
    }

    /// Whether the distance patch of a ray with this frame provably vanishes at most once.
    #[inline]
    fn single_root(&self, frame: &RayFrame) -> bool {
        self.cone.as_ref().is_some_and(|c| c.single_root(frame))
    }
}

/// The single-root test of [`Pretest`]: [`single_root`] with the differences of
/// consecutive control points bounded before projection. The differences along u lie in the
/// box of centre ā and half-extents `a_extent` in the piece's frame `axes` (ā's direction,
/// the tangent across it, the normal ā × b̄); its projection into the ray's plane lies in the
/// 2-D box of centre Πā and half-extents Σₖ hₖ·|Π eₖ| (per coordinate), and so in the disc
/// around Πā of that box's half-diagonal: the disc of [`single_root`], from ten dot products
/// instead of the projected net. It is nearly as tight: a ray near the normal hardly sees
/// the differences' spread along it (the curvature), an oblique one sees the tangent plane
/// foreshortened, as the projected differences are.
#[derive(Clone, Copy, Debug)]
struct SingleRootCone {
    a: DVec3,
    b: DVec3,
    axes: [DVec3; 3],
    a_extent: DVec3,
    b_extent: DVec3,
    /// (‖ā‖, ‖b̄‖).
    lengths: (f64, f64),
    /// ‖ā × b̄‖.
    area: f64,
    /// The slack of the quick test: r_a‖b̄‖ + r_b‖ā‖ + r_a·r_b plus rounding, with the
    /// boxes' half-diagonals r_a, r_b.
    quick_slack: f64,
}

impl SingleRootCone {
    fn new(a: DVec3, b: DVec3, axes: [DVec3; 3], a_extent: DVec3, b_extent: DVec3) -> Self {
        let (la, lb) = (a.length(), b.length());
        let (ra, rb) = (a_extent.length(), b_extent.length());
        Self {
            a,
            b,
            axes,
            a_extent,
            b_extent,
            lengths: (la, lb),
            area: a.cross(b).length(),
            quick_slack: (ra * lb + rb * la + ra * rb) * (1.0 + gamma(4))
                + 16.0 * f64::EPSILON * (la + ra) * (lb + rb),
        }
    }

    /// First the quick test, which bounds every projected length by the 3-D one: with
    /// d̂·(ā × b̄) = ‖ā × b̄‖ cos θ, one dot product. It holds for most rays near the normal;
    /// where it fails, the projected boxes decide.
    #[inline]
    fn single_root(&self, frame: &RayFrame) -> bool {
        let cos = frame.dir.dot(self.axes[2]).abs() / frame.dir_length;
        self.area * cos > self.quick_slack || self.projected(frame)
    }

    #[inline]
    fn projected(&self, frame: &RayFrame) -> bool {
        let project = |v: DVec3| DVec2::new(frame.n1.dot(v), frame.n2.dot(v));
        let e = self.axes.map(|axis| project(axis).abs());
        // The disc radius of a box of half-extents h: the projections of the unit axes are
        // rounded by γ₃ per coordinate, the sums and the norm by a few ulps.
        let radius = |h: DVec3| {
            (e[0] * h.x + e[1] * h.y + e[2] * h.z).length() * (1.0 + gamma(8))
                + gamma(4) * 2.0 * (h.x + h.y + h.z)
        };
        let (a, b) = (project(self.a), project(self.b));
        let (ra, rb) = (radius(self.a_extent), radius(self.b_extent));
        let (la, lb) = (a.length(), b.length());
        // As in single_root: the last term bounds the rounding of the projections (a few
        // ulps of ‖ā‖ and ‖b̄‖, not of their projections), of the determinant and of the
        // slack.
        a.perp_dot(b).abs() - (ra * lb + rb * la + ra * rb)
            > 16.0 * f64::EPSILON * (self.lengths.0 + ra) * (self.lengths.1 + rb)
    }
}

/// The outcome of [`ClippingIntersector::pretest`].
enum Pretested {
    /// The ray provably misses the patch (in the frame's interval).
    Miss,
    /// The patch's only root.
    Hit(NewtonRoot),
    /// Undecided: clip. `handed_over` when the early handover to Newton on the whole patch
    /// was already tried (and failed), so that clipping does not try it again.
    Clip { handed_over: bool },
}

/// A parameter direction of the patch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Dir {
    U = 0,
    V = 1,
}

impl Dir {
    fn other(self) -> Dir {
        match self {
            Dir::U => Dir::V,
            Dir::V => Dir::U,
        }
    }
}

/// A rectangle of the original parameter domain.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Region {
    u0: f64,
    u1: f64,
    v0: f64,
    v1: f64,
    /// Least t of its control points (the region can hold no hit nearer than this).
    t_near: f64,
}

impl Region {
    const FULL: Region = Region {
        u0: 0.0,
        u1: 1.0,
        v0: 0.0,
        v1: 1.0,
        t_near: f64::NEG_INFINITY,
    };

    fn width(&self, dir: Dir) -> f64 {
        match dir {
            Dir::U => self.u1 - self.u0,
            Dir::V => self.v1 - self.v0,
        }
    }

    fn contains(&self, u: f64, v: f64) -> bool {
        u >= self.u0 && u <= self.u1 && v >= self.v0 && v <= self.v1
    }

    /// The point of local coordinates (s, t) ∈ [0, 1]².
    fn at(&self, (s, t): (f64, f64)) -> (f64, f64) {
        (
            self.u0 + s * (self.u1 - self.u0),
            self.v0 + t * (self.v1 - self.v0),
        )
    }

    fn centre(&self) -> (f64, f64) {
        (0.5 * (self.u0 + self.u1), 0.5 * (self.v0 + self.v1))
    }

    /// The region with its `dir` interval replaced by the local sub-interval [a, b].
    fn restricted(self, dir: Dir, a: f64, b: f64) -> Region {
        let map = |lo: f64, hi: f64| {
            let w = hi - lo;
            (lo + a * w, if b >= 1.0 { hi } else { lo + b * w })
        };
        match dir {
            Dir::U => {
                let (u0, u1) = map(self.u0, self.u1);
                Region { u0, u1, ..self }
            }
            Dir::V => {
                let (v0, v1) = map(self.v0, self.v1);
                Region { v0, v1, ..self }
            }
        }
    }

    /// The region grown by its own size on every side, and by at least
    /// [`newton::PARAM_SLACK`]: where Newton from its centre may wander, and where a root it
    /// finds counts as the region's root.
    fn newton_bounds(&self) -> ParamRegion {
        let wu = (self.u1 - self.u0).max(newton::PARAM_SLACK);
        let wv = (self.v1 - self.v0).max(newton::PARAM_SLACK);
        ParamRegion {
            u_min: self.u0 - wu,
            u_max: self.u1 + wu,
            v_min: self.v0 - wv,
            v_max: self.v1 + wv,
        }
    }
}

/// Bounds on the rounding error of a net's ray-frame coordinates: `xy` for the two plane
/// distances, `t` for the ray parameter.
#[derive(Clone, Copy, Debug)]
struct Pad {
    xy: f64,
    t: f64,
}

/// The fixed-capacity stack of pending regions.
#[derive(Debug)]
struct RegionStack {
    items: [Region; STACK_CAPACITY],
    len: usize,
}

impl RegionStack {
    fn new() -> Self {
        Self {
            items: [Region::default(); STACK_CAPACITY],
            len: 0,
        }
    }

    /// False when full (the region is dropped).
    fn push(&mut self, r: Region) -> bool {
        if self.len == STACK_CAPACITY {
            return false;
        }
        self.items[self.len] = r;
        self.len += 1;
        true
    }

    fn pop(&mut self) -> Option<Region> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.items[self.len])
    }
}

/// The working nets of one call: the projected patch, the current region, and a spare for
/// splitting. Each holds `(m + 1)(n + 1)` ray-frame points, line by line like the patch.
struct Nets<'a> {
    root: &'a mut [DVec3],
    cur: &'a mut [DVec3],
    spare: &'a mut [DVec3],
    /// Whether `root` already holds the projected patch, and `cur` a copy of it.
    projected: bool,
}

impl ClippingIntersector {
    /// Prepares `patch` for intersection at the relative `tolerance`: hits lie within
    /// `tolerance · diagonal` of the ray (see [`crate::DEFAULT_TOLERANCE`]); a non-finite
    /// tolerance means the default.
    pub fn new(patch: &BezierPatch, tolerance: f64) -> Self {
        let tolerance = NewtonTolerance::new(patch, tolerance);
        let net = patch.bounds();
        let diagonal = net.diagonal();
        // Reported points are S(u, v) at parameters up to PARAM_SLACK outside [0, 1]² (where
        // ‖∂S/∂u‖ ≤ m·diagonal), within the residual of the ray, evaluated with rounding.
        let degree = patch.degree_u().max(patch.degree_v()).max(1) as f64;
        let slack = tolerance.residual
            + newton::PARAM_SLACK * degree * diagonal
            + tolerance.eval_error.max_element();
        Self {
            patch: patch.clone(),
            tolerance,
            bounds: net.padded(slack),
            diagonal,
            pretest: Pretest::new(patch),
        }
    }

    pub fn patch(&self) -> &BezierPatch {
        &self.patch
    }

    /// The search shared by `intersect` and `intersect_p`: finds the working buffers and
    /// runs [`Self::search_in`].
    fn search(&self, ray: &Ray, any_hit: bool, work: &mut Work) -> Option<PatchHit> {
        // A patch without extent (all points equal) or with non-finite points has no area to hit.
        if !(self.diagonal > 0.0 && self.diagonal.is_finite()) {
            return None;
        }
        let frame = RayFrame::new(ray)?;
        self.intersect_in_frame(&frame, any_hit, work)
    }

    /// [`PatchIntersector::intersect`] (or, with `any_hit`, `intersect_p`) for a ray given by
    /// its frame, so that a caller testing one ray against many patches builds the frame once.
    pub fn intersect_in_frame(
        &self,
        frame: &RayFrame,
        any_hit: bool,
        work: &mut Work,
    ) -> Option<PatchHit> {
        self.intersect_in_frame_leaving(frame, None, any_hit, work)
    }

    /// [`Self::intersect_in_frame`] for a ray `leaving` a point of this patch: where the
    /// cone test proves that the ray's line crosses the patch at most once and the point lies
    /// in it (the ray not near tangent there: |cos θ| ≥ [`MIN_EXCLUSION_COS`]), that crossing
    /// is the one just behind the ray's origin, and the patch holds no root in the interval:
    /// no projection of the net and no Newton (which would converge there and reject it).
    pub fn intersect_in_frame_leaving(
        &self,
        frame: &RayFrame,
        leaving: Option<&LeavingPoint>,
        any_hit: bool,
        work: &mut Work,
    ) -> Option<PatchHit> {
        if !(self.diagonal > 0.0 && self.diagonal.is_finite()) {
            return None;
        }
        let handed_over = match self.pretest(frame, leaving, work) {
            Pretested::Miss => return None,
            Pretested::Hit(root) => {
                return Some(newton::hit_from_root(&self.patch, &self.tolerance, &root));
            }
            Pretested::Clip { handed_over } => handed_over,
        };
        let frame = *frame;
        let count = self.patch.points().len();
        let root = if count <= 16 {
            self.search_inline::<16>(&frame, handed_over, any_hit, work)
        } else if count <= INLINE_POINTS {
            self.search_inline::<INLINE_POINTS>(&frame, handed_over, any_hit, work)
        } else {
            SCRATCH.with(|cell| match cell.try_borrow_mut() {
                Ok(mut buf) => {
                    if buf.len() < 3 * count {
                        buf.resize(3 * count, DVec3::ZERO);
                    }
                    let nets = split_nets(&mut buf[..3 * count]);
                    self.search_in(&frame, nets, handed_over, any_hit, work)
                }
                // Unreachable (the search never re-enters), but never panic over it.
                Err(_) => {
                    let mut buf = vec![DVec3::ZERO; 3 * count];
                    self.search_in(&frame, split_nets(&mut buf), handed_over, any_hit, work)
                }
            })
        }?;
        Some(newton::hit_from_root(&self.patch, &self.tolerance, &root))
    }

    /// The tests made from the four corners before the whole net is projected (see
    /// [`Pretest`]): a miss outside the corners' grown box, and, where the cone test proves a
    /// single root, the early handover of the whole patch to Newton, as
    /// [`Self::search_in`] would make it (the same start from the same projected corners).
    fn pretest(
        &self,
        frame: &RayFrame,
        leaving: Option<&LeavingPoint>,
        work: &mut Work,
    ) -> Pretested {
        let points = self.patch.points();
        let (m, n) = (self.patch.degree_u(), self.patch.degree_v());
        let w = m + 1;
        let corners = [0, m, n * w, n * w + m].map(|k| frame.project(points[k]));
        let dir_len = frame.dir_length;
        // The projection's rounding bound, as for the whole net in `search_in`, with the
        // corners' reach; one more ulp for the sums with it in the comparisons below.
        let reach = corners
            .iter()
            .map(|q| q.truncate().length_squared() + (q.z * dir_len).powi(2))
            .fold(0.0, f64::max)
            .sqrt();
        let pad_xy = gamma(7) * reach + self.pretest.flatness * (1.0 + f64::EPSILON);
        let pad_t = (gamma(7) * reach + self.pretest.flatness * (1.0 + f64::EPSILON)) / dir_len
            * (1.0 + gamma(2));
        let lo = corners[0].min(corners[1]).min(corners[2].min(corners[3]));
        let hi = corners[0].max(corners[1]).max(corners[2].max(corners[3]));
        if lo.x > pad_xy
            || hi.x < -pad_xy
            || lo.y > pad_xy
            || hi.y < -pad_xy
            || lo.z - pad_t > frame.t_max
            || hi.z + pad_t < frame.t_min
            || separated_from_origin(corners.map(DVec3::truncate), pad_xy + gamma(8) * reach)
        {
            work.nodes_visited += 1;
            return Pretested::Miss;
        }
        if !self.pretest.single_root(frame) {
            return Pretested::Clip { handed_over: false };
        }
        if leaving.is_some_and(|p| {
            p.lies_in(&ParamRegion::UNIT) && p.cos_incidence.abs() >= MIN_EXCLUSION_COS
        }) {
            work.nodes_visited += 1;
            return Pretested::Miss;
        }
        let Some(start) = affine_root(corners.map(DVec3::truncate)) else {
            return Pretested::Clip { handed_over: true };
        };
        match self.newton_single(frame, &Region::FULL, start, frame.t_max, work) {
            SingleRoot::Found(root) => {
                work.nodes_visited += 1;
                Pretested::Hit(root)
            }
            SingleRoot::OutsideInterval => {
                work.nodes_visited += 1;
                Pretested::Miss
            }
            SingleRoot::Undecided => Pretested::Clip { handed_over: true },
        }
    }

    /// The search with the nets in arrays of `N ≥ (m + 1)(n + 1)` points on the stack,
    /// filled by the projection itself (no separate zeroing): `cur` starts as a copy of the
    /// projected `root`, `spare` is only ever written before it is read.
    fn search_inline<const N: usize>(
        &self,
        frame: &RayFrame,
        handed_over: bool,
        any_hit: bool,
        work: &mut Work,
    ) -> Option<NewtonRoot> {
        let points = self.patch.points();
        let count = points.len();
        let mut root: [DVec3; N] =
            std::array::from_fn(|k| points.get(k).map_or(DVec3::ZERO, |p| frame.project(*p)));
        let mut cur = root;
        let mut spare = root;
        let nets = Nets {
            root: &mut root[..count],
            cur: &mut cur[..count],
            spare: &mut spare[..count],
            projected: true,
        };
        self.search_in(frame, nets, handed_over, any_hit, work)
    }

    /// Bézier clipping proper. Returns the closest root with t in the frame's interval (any
    /// root if `any_hit`); `handed_over` when the early handover of the whole patch has
    /// been tried already.
    fn search_in(
        &self,
        frame: &RayFrame,
        nets: Nets<'_>,
        handed_over: bool,
        any_hit: bool,
        work: &mut Work,
    ) -> Option<NewtonRoot> {
        let Nets {
            root,
            mut cur,
            mut spare,
            projected,
        } = nets;
        let m = self.patch.degree_u();
        let n = self.patch.degree_v();
        let dir_len = frame.dir.length();

        // Project, and bound the rounding of the projection: w = P − o is rounded per
        // component (ε‖w‖), each dot product with a unit normal adds γ₃‖w‖, and the basis
        // is orthonormal only up to a few ε, which tilts the planes by that much (≤ 2ε‖w‖ at
        // the control points).
        if !projected {
            for (r, p) in root.iter_mut().zip(self.patch.points()) {
                *r = frame.project(*p);
            }
            cur.copy_from_slice(root);
        }
        // ‖P − o‖ from the frame coordinates (t is in units of ‖d‖).
        let reach = root
            .iter()
            .map(|q| q.truncate().length_squared() + (q.z * dir_len).powi(2))
            .fold(0.0, f64::max)
            .sqrt();
        let root_pad = Pad {
            xy: gamma(6) * reach,
            t: gamma(6) * reach / dir_len,
        };
        // A region re-extracted from the root: two restrictions per direction.
        let root_box = net_box(root);
        let extracted_pad = {
            let b = root_box;
            let levels = 6 * (m + n) as u32;
            Pad {
                xy: root_pad.xy
                    + gamma(levels) * b.min.abs().max(b.max.abs()).truncate().max_element(),
                t: root_pad.t + gamma(levels) * b.min.z.abs().max(b.max.z.abs()),
            }
        };
        // The residual at which a region counts as converged: the requested tolerance, but
        // never below what the padded hull test can resolve.
        let accept = self.tolerance.residual.max(4.0 * extracted_pad.xy);
        let newton_start = (NEWTON_START * self.diagonal).max(accept);

        let mut t_far = frame.t_max;
        let mut best: Option<NewtonRoot> = None;
        // Created on the first split: most calls never split.
        let mut stack: Option<RegionStack> = None;
        let mut region = Region::FULL;
        let mut pad = root_pad;
        let mut stalled = [false; 2];
        let mut next_dir = if m > 0 { Dir::U } else { Dir::V };
        let mut newton_tried = false;
        let mut single_tried = handed_over;
        let mut clips = 0u64;
        // The box of `cur` when already known (it is the root's on the first step).
        let mut cur_box = Some(root_box);
        work.nodes_visited += 1;

        loop {
            let keep = 'step: {
                let b = cur_box.take().unwrap_or_else(|| net_box(cur));
                if b.min.x > pad.xy || b.max.x < -pad.xy || b.min.y > pad.xy || b.max.y < -pad.xy {
                    break 'step false;
                }
                if b.min.z - pad.t > t_far || b.max.z + pad.t < frame.t_min {
                    break 'step false;
                }
                let e = b.extent();
                let size = e.x.max(e.y).max(e.z * dir_len);
                if !single_tried && size > newton_start && single_root(cur, m, n, pad.xy) {
                    // The region holds at most one root: where Newton from its centre
                    // converges inside it, that root is the region's only one.
                    single_tried = true;
                    // With no affine root in reach the model's root lies far outside: most
                    // likely a miss, which a clip rejects for less than a failed Newton costs.
                    if let Some(start) = affine_root(corners(cur, m, n)) {
                        match self.newton_single(frame, &region, region.at(start), t_far, work) {
                            SingleRoot::Found(r) => {
                                if keep_nearest(&mut best, &mut t_far, r) && any_hit {
                                    return best;
                                }
                                if region.contains(r.u, r.v) {
                                    break 'step false;
                                }
                            }
                            SingleRoot::OutsideInterval => break 'step false,
                            SingleRoot::Undecided => {}
                        }
                    }
                }
                if size <= newton_start && (!newton_tried || size <= accept) {
                    newton_tried = true;
                    if let Some(r) = self.newton_from(frame, &region, region.centre(), t_far, work)
                    {
                        if keep_nearest(&mut best, &mut t_far, r) && any_hit {
                            return best;
                        }
                        if region.newton_bounds().contains(r.u, r.v) {
                            break 'step false;
                        }
                    }
                    if size <= accept {
                        // Converged by clipping alone: the centre is within the tolerance.
                        if let Some(r) = self.centre_root(frame, region, t_far) {
                            t_far = r.t;
                            best = Some(r);
                            if any_hit {
                                return best;
                            }
                        }
                        break 'step false;
                    }
                }
                if clips >= MAX_CLIP_ITERATIONS {
                    work.cap_hits += 1;
                    return best;
                }
                // Directions that can still shrink: a positive degree and a parameter width
                // not yet at the resolution of f64.
                let can = |r: &Region, d: Dir| {
                    let degree = if d == Dir::U { m } else { n };
                    degree > 0 && r.width(d) > 4.0 * f64::EPSILON
                };
                let dir = if can(&region, next_dir) {
                    next_dir
                } else if can(&region, next_dir.other()) {
                    next_dir.other()
                } else {
                    // Nothing left to clip: the region is as small as f64 allows.
                    if let Some(r) = self.centre_root(frame, region, t_far) {
                        t_far = r.t;
                        best = Some(r);
                        if any_hit {
                            return best;
                        }
                    }
                    break 'step false;
                };
                next_dir = dir.other();
                clips += 1;
                work.clip_iterations += 1;
                let Some((a, b_)) = clip_interval(cur, m, n, dir, pad.xy) else {
                    break 'step false;
                };
                let a = (a - PARAM_PAD).max(0.0);
                let b_ = (b_ + PARAM_PAD).min(1.0);
                if a > 0.0 || b_ < 1.0 {
                    let degree = if dir == Dir::U { m } else { n };
                    restrict(cur, m, n, dir, a, b_);
                    pad = grown(pad, &b, 6 * degree as u32);
                    region = region.restricted(dir, a, b_);
                }
                stalled[dir as usize] = b_ - a > STALL_FRACTION;
                let other = dir.other();
                if stalled[dir as usize] && (stalled[other as usize] || !can(&region, other)) {
                    // Split along the longer side that can still shrink.
                    let split_dir = if !can(&region, other) {
                        dir
                    } else if !can(&region, dir) {
                        other
                    } else if net_length(cur, m, n, Dir::U, dir_len)
                        >= net_length(cur, m, n, Dir::V, dir_len)
                    {
                        Dir::U
                    } else {
                        Dir::V
                    };
                    work.patches_split += 1;
                    let degree = if split_dir == Dir::U { m } else { n };
                    let b = net_box(cur);
                    spare.copy_from_slice(cur);
                    restrict(cur, m, n, split_dir, 0.0, 0.5);
                    restrict(spare, m, n, split_dir, 0.5, 1.0);
                    pad = grown(pad, &b, 3 * degree as u32);
                    let lower = region.restricted(split_dir, 0.0, 0.5);
                    // The upper half starts a few ulps below the midpoint, so that the two
                    // halves overlap whatever the rounding of the midpoint.
                    let mut upper = region.restricted(split_dir, 0.5, 1.0);
                    match split_dir {
                        Dir::U => upper.u0 -= 4.0 * f64::EPSILON * upper.u0.abs(),
                        Dir::V => upper.v0 -= 4.0 * f64::EPSILON * upper.v0.abs(),
                    }
                    let near_lower = net_box(cur).min.z;
                    let near_upper = net_box(spare).min.z;
                    // Pursue the half nearer along the ray, push the other.
                    let (go, go_near, push, push_near) = if near_lower <= near_upper {
                        (lower, near_lower, upper, near_upper)
                    } else {
                        std::mem::swap(&mut cur, &mut spare);
                        (upper, near_upper, lower, near_lower)
                    };
                    region = Region {
                        t_near: go_near,
                        ..go
                    };
                    let pushed = Region {
                        t_near: push_near - pad.t,
                        ..push
                    };
                    if !stack.get_or_insert_with(RegionStack::new).push(pushed) {
                        work.cap_hits += 1;
                    }
                    work.nodes_visited += 1;
                    stalled = [false; 2];
                    newton_tried = false;
                    single_tried = false;
                }
                true
            };
            if keep {
                continue;
            }
            // Next pending region that may still hold a nearer hit.
            loop {
                let Some(r) = stack.as_mut().and_then(RegionStack::pop) else {
                    return best;
                };
                if r.t_near > t_far {
                    continue;
                }
                region = r;
                cur.copy_from_slice(root);
                restrict(cur, m, n, Dir::U, r.u0, r.u1);
                restrict(cur, m, n, Dir::V, r.v0, r.v1);
                pad = extracted_pad;
                stalled = [false; 2];
                newton_tried = false;
                single_tried = false;
                work.nodes_visited += 1;
                break;
            }
        }
    }

    /// Newton from `start` (patch parameters) within `region`'s Newton bounds, for roots
    /// nearer than `t_far`, polished to [`EARLY_POLISH`] of the tolerance.
    fn newton_from(
        &self,
        frame: &RayFrame,
        region: &Region,
        start: (f64, f64),
        t_far: f64,
        work: &mut Work,
    ) -> Option<NewtonRoot> {
        let frame = frame.with_t_max(t_far);
        self.newton_anywhere(&frame, region, start, work)?
            .accepted(&frame)
    }

    /// [`Self::newton_from`] without the acceptance test (the frame's interval is the
    /// search's): where Newton converged, whether or not in the patch and the interval.
    fn newton_anywhere(
        &self,
        frame: &RayFrame,
        region: &Region,
        start: (f64, f64),
        work: &mut Work,
    ) -> Option<NewtonRoot> {
        // `tolerance` with its residual scaled by EARLY_POLISH (made here rather than
        // stored: the pieces' bytes).
        let mut early = self.tolerance;
        early.residual *= EARLY_POLISH;
        newton::refine_anywhere(
            &self.patch,
            frame,
            &early,
            start,
            &region.newton_bounds(),
            work,
        )
        .ok()
    }

    /// [`Self::newton_from`] on a region whose distance patch provably vanishes at most once
    /// (`single_root`), which also tells when the region holds no root in the interval:
    /// when Newton converges inside the region, that root is the region's only one, and if
    /// its t lies outside `[t_min, t_far]` by more than its uncertainty, no clip can find
    /// another. The uncertainty: the converged point is within its residual r (plus the
    /// evaluation's rounding e) of the ray's line, and the surface crosses the line at angle
    /// θ to its normal, so the crossing lies within (r + e)/|cos θ| of the point along the
    /// ray, to first order; four times that, plus the rounding of t. That is the common case
    /// of a secondary ray leaving its own surface (its root at t ≈ −offset/|cos θ| lies
    /// before t_min = 0; the offset is twice the convergence radius, against the polished
    /// r ≈ 1e-3 of it here) and of one whose root lies beyond an occluder or its light.
    fn newton_single(
        &self,
        frame: &RayFrame,
        region: &Region,
        start: (f64, f64),
        t_far: f64,
        work: &mut Work,
    ) -> SingleRoot {
        let frame = frame.with_t_max(t_far);
        let Some(root) = self.newton_anywhere(&frame, region, start, work) else {
            return SingleRoot::Undecided;
        };
        if let Some(accepted) = root.accepted(&frame) {
            return SingleRoot::Found(accepted);
        }
        let cos = root.cos_incidence.abs();
        if !region.contains(root.u, root.v) || cos.is_nan() || cos < MIN_EXCLUSION_COS {
            return SingleRoot::Undecided;
        }
        let distance = root.residual + self.tolerance.eval_error.length();
        let t_rounding = gamma(8) * (root.t.abs() + frame.origin_magnitude / frame.dir_length);
        let margin = 4.0 * distance / (frame.dir_length * cos) + t_rounding;
        if root.t < frame.t_min - margin || root.t > t_far + margin {
            SingleRoot::OutsideInterval
        } else {
            SingleRoot::Undecided
        }
    }

    /// The root reported for a region that clipping has shrunk to the tolerance: S at its
    /// centre, if its t lies in `[t_min, t_far)`.
    fn centre_root(&self, frame: &RayFrame, region: Region, t_far: f64) -> Option<NewtonRoot> {
        let (u, v) = region.centre();
        let point = self.patch.eval(u, v);
        let p = frame.project(point);
        let t = p.z;
        (t >= frame.t_min && t < t_far).then_some(NewtonRoot {
            u,
            v,
            t,
            point,
            residual: DVec2::new(p.x, p.y).length(),
            // Not needed by anything downstream of clipping; unknown here.
            cos_incidence: f64::NAN,
            tangent_cross: None,
        })
    }
}

/// What Newton tells of a region that holds at most one root ([`ClippingIntersector::newton_single`]).
enum SingleRoot {
    /// A root in the patch and the interval (not necessarily in the region).
    Found(NewtonRoot),
    /// The region's only root lies outside the interval: it holds none in it.
    OutsideInterval,
    /// Neither: clipping must decide.
    Undecided,
}

/// The smallest |cos θ| (of the angle between the ray and the normal at a root) at which
/// [`ClippingIntersector::newton_single`] trusts a root's t to exclude the interval: nearer
/// to tangent, t is too ill-conditioned (its error grows as 1/|cos θ|), and at poles θ is
/// undefined (NaN). The value of subdivision's `MIN_TWIN_COS` (≈ 87°).
const MIN_EXCLUSION_COS: f64 = 0.05;

/// Keeps `root` as the search's best when it is nearer than `t_far` (or the first found),
/// and says whether it did.
fn keep_nearest(best: &mut Option<NewtonRoot>, t_far: &mut f64, root: NewtonRoot) -> bool {
    if root.t < *t_far || best.is_none() {
        *t_far = root.t;
        *best = Some(root);
        true
    } else {
        false
    }
}

/// Splits one buffer into the three nets.
fn split_nets(buf: &mut [DVec3]) -> Nets<'_> {
    let count = buf.len() / 3;
    let (root, rest) = buf.split_at_mut(count);
    let (cur, spare) = rest.split_at_mut(count);
    Nets {
        root,
        cur,
        spare,
        projected: false,
    }
}

fn net_box(net: &[DVec3]) -> Aabb {
    Aabb::from_points(net)
}

/// `pad` after `levels` more lerps of values bounded by the box `b`.
fn grown(pad: Pad, b: &Aabb, levels: u32) -> Pad {
    let g = gamma(levels);
    Pad {
        xy: pad.xy + g * b.min.abs().max(b.max.abs()).truncate().max_element(),
        t: pad.t + g * b.min.z.abs().max(b.max.z.abs()),
    }
}

/// The curves of the net along `dir`: (first index, stride, number of points) of each.
fn curves(m: usize, n: usize, dir: Dir) -> impl Iterator<Item = (usize, usize, usize)> {
    let w = m + 1;
    let (count, start_step, stride, len) = match dir {
        Dir::U => (n + 1, w, 1, m + 1),
        Dir::V => (m + 1, 1, w, n + 1),
    };
    (0..count).map(move |k| (k * start_step, stride, len))
}

/// Replaces every curve of the net along `dir` by its part over the local [a, b]
/// (`[0, 0.5]` and `[0.5, 1]` are the halves of a split).
fn restrict(net: &mut [DVec3], m: usize, n: usize, dir: Dir, a: f64, b: f64) {
    if a <= 0.0 && b >= 1.0 {
        return;
    }
    // [a, b] of the original is [a/b, 1] of the part over [0, b]; a ≤ b keeps the quotient
    // ≤ 1 after rounding.
    let s = if b >= 1.0 {
        a
    } else if b > 0.0 {
        a / b
    } else {
        0.0
    };
    for (start, stride, len) in curves(m, n, dir) {
        match len {
            2 => restrict_fixed::<2>(net, start, stride, a, b, s),
            3 => restrict_fixed::<3>(net, start, stride, a, b, s),
            4 => restrict_fixed::<4>(net, start, stride, a, b, s),
            _ => {
                if b < 1.0 {
                    keep_left(net, start, stride, len, b);
                }
                if a > 0.0 {
                    keep_right(net, start, stride, len, s);
                }
            }
        }
    }
}

/// [`restrict`] for one curve of `L` points, in a local array the compiler can unroll
/// (degrees 1–3, the common case).
fn restrict_fixed<const L: usize>(
    net: &mut [DVec3],
    start: usize,
    stride: usize,
    a: f64,
    b: f64,
    s: f64,
) {
    let mut p: [DVec3; L] = std::array::from_fn(|k| net[start + k * stride]);
    // The same sweeps as keep_left and keep_right, written out so that they unroll.
    if b < 1.0 {
        for r in 1..L {
            for k in (r..L).rev() {
                p[k] = p[k - 1].lerp(p[k], b);
            }
        }
    }
    if a > 0.0 {
        for r in 1..L {
            for k in 0..L - r {
                p[k] = p[k].lerp(p[k + 1], s);
            }
        }
    }
    for (k, q) in p.into_iter().enumerate() {
        net[start + k * stride] = q;
    }
}

/// In-place de Casteljau: the curve `net[start + k·stride]`, k < len, becomes its part over
/// [0, t]. Sweeping each level from the top leaves bₖ ← b₀ᵏ (the first column of the
/// triangle) without a second buffer.
fn keep_left(net: &mut [DVec3], start: usize, stride: usize, len: usize, t: f64) {
    for r in 1..len {
        for k in (r..len).rev() {
            let i = start + k * stride;
            net[i] = net[i - stride].lerp(net[i], t);
        }
    }
}

/// In-place de Casteljau: the curve becomes its part over [t, 1] (bₖ ← bₖⁿ⁻ᵏ, the diagonal).
fn keep_right(net: &mut [DVec3], start: usize, stride: usize, len: usize, t: f64) {
    for r in 1..len {
        for k in 0..len - r {
            let i = start + k * stride;
            net[i] = net[i].lerp(net[i + stride], t);
        }
    }
}

/// Whether the distance patch D of `net` (its x, y) vanishes at most once on the region: the
/// cones of its partial derivatives contain no two parallel vectors (Sederberg, Meyers, "Loop
/// detection in surface patch intersections", CAGD 1988). If D(p) = D(q) for p ≠ q, then
/// 0 = ∫ (D_u Δu + D_v Δv) along the segment pq = Δu·a + Δv·b with a in the convex cone of
/// D_u and b in that of D_v, so a ∥ b (or one of them is zero). D_u/m lies in the convex hull
/// of the differences of consecutive points along u (likewise D_v/n), so in the disc of
/// centre ā and radius r_a around their box; det(a, b) ≥ |det(ā, b̄)| − r_a‖b̄‖ − r_b‖ā‖ −
/// r_a·r_b for every a, b of the two discs, and positivity excludes parallel pairs (and zero).
/// The discs are widened by the rounding of the differences: 2·`pad` (the points' bound)
/// plus a few ulps of their size.
fn single_root(net: &[DVec3], m: usize, n: usize, pad: f64) -> bool {
    if m == 0 || n == 0 {
        return false;
    }
    let w = m + 1;
    let disc = |lo: DVec2, hi: DVec2| {
        let centre = 0.5 * (lo + hi);
        let radius = 0.5 * (hi - lo).length();
        let r = radius + 2.0 * pad + 4.0 * f64::EPSILON * (centre.length() + radius);
        (centre, r)
    };
    let (mut lo, mut hi) = (DVec2::INFINITY, DVec2::NEG_INFINITY);
    for i in 0..=n {
        for j in 0..m {
            let d = net[i * w + j + 1].truncate() - net[i * w + j].truncate();
            lo = lo.min(d);
            hi = hi.max(d);
        }
    }
    let (a, ra) = disc(lo, hi);
    let (mut lo, mut hi) = (DVec2::INFINITY, DVec2::NEG_INFINITY);
    for i in 0..n {
        for j in 0..=m {
            let d = net[(i + 1) * w + j].truncate() - net[i * w + j].truncate();
            lo = lo.min(d);
            hi = hi.max(d);
        }
    }
    let (b, rb) = disc(lo, hi);
    let (la, lb) = (a.length(), b.length());
    // The last term bounds the rounding of the determinant and of the slack (a few ulps of
    // the products).
    a.perp_dot(b).abs() - (ra * lb + rb * la + ra * rb) > 8.0 * f64::EPSILON * (la + ra) * (lb + rb)
}

/// Whether the normal of one of the four edges of the quadrilateral `corners` (in the order
/// of [`corners`]) separates the origin from the corners' convex hull grown by `margin`
/// (separating axes: the hull's extent along the normal is that of its vertices). The
/// box test of the caller covers the coordinate axes; for the quadrilateral of a small piece
/// seen at an angle (not aligned with the frame's axes) the edges separate much more tightly:
/// they reject rays through the piece's box that meet a neighbour across a shared edge.
/// `margin` includes the rounding of the side values: a few ulps of ‖e‖ times the corners'
/// reach, which the caller adds.
fn separated_from_origin([c00, c01, c10, c11]: [DVec2; 4], margin: f64) -> bool {
    // Around the quadrilateral: each edge with the two corners off it.
    [
        (c00, c01, c10, c11),
        (c01, c11, c00, c10),
        (c11, c10, c01, c00),
        (c10, c00, c11, c01),
    ]
    .into_iter()
    .any(|(p, q, r, s)| {
        let e = q - p;
        // Side values relative to p (p and q are at 0): of the origin and of r and s.
        let origin = -e.perp_dot(p);
        let (sr, ss) = (e.perp_dot(r - p), e.perp_dot(s - p));
        let grown = margin * e.length();
        origin < sr.min(ss).min(0.0) - grown || origin > sr.max(ss).max(0.0) + grown
    })
}

/// How far outside [0, 1]² (in local coordinates) the affine model's root may lie for an
/// early handover to be tried; beyond it the ray most likely misses the region (or meets it
/// at its edge, which clipping then finds). Measured on the 256×192 bench view: 0.5, 0.25,
/// 0.1, 0.03, 0 cost 3 434, 3 387, 3 347, 3 334, 3 372 instructions per camera ray.
const AFFINE_REACH: f64 = 0.03;

/// Newton's start for an early handover: where the affine model of the distance patch at
/// the region's centre, D ≈ c + (s − ½)·a + (t − ½)·b from its corner points, vanishes, in
/// local coordinates clamped to [0, 1]² (the centre where that model is singular). Newton
/// then starts about one quadratic step nearer the root than from the centre.
fn affine_root([c00, c01, c10, c11]: [DVec2; 4]) -> Option<(f64, f64)> {
    let c = 0.25 * (c00 + c01 + c10 + c11);
    let a = 0.5 * ((c01 - c00) + (c11 - c10));
    let b = 0.5 * ((c10 - c00) + (c11 - c01));
    let det = a.perp_dot(b);
    let s = 0.5 - c.perp_dot(b) / det;
    let t = 0.5 - a.perp_dot(c) / det;
    let near = |x: f64| (-AFFINE_REACH..=1.0 + AFFINE_REACH).contains(&x);
    (near(s) && near(t)).then(|| (s.clamp(0.0, 1.0), t.clamp(0.0, 1.0)))
}

/// The distances (x, y) of the net's corners (0, 0), (0, m), (n, 0), (n, m) as (v, u).
fn corners(net: &[DVec3], m: usize, n: usize) -> [DVec2; 4] {
    let w = m + 1;
    [0, m, n * w, n * w + m].map(|k| net[k].truncate())
}

/// Total length of the net's polygon legs along `dir`, in distance units (t scaled by ‖d‖).
fn net_length(net: &[DVec3], m: usize, n: usize, dir: Dir, dir_len: f64) -> f64 {
    let scale = DVec3::new(1.0, 1.0, dir_len);
    let mut total = 0.0;
    for (start, stride, len) in curves(m, n, dir) {
        for k in 1..len {
            let i = start + k * stride;
            total += ((net[i] - net[i - stride]) * scale).length();
        }
    }
    total
}

/// One clip: the local interval [a, b] ⊆ [0, 1] of `dir` outside which the distance patch
/// (the x, y of the net) cannot vanish, or `None` if it vanishes nowhere. Distances are
/// widened by `pad` (their rounding bound), so the interval is conservative.
fn clip_interval(net: &[DVec3], m: usize, n: usize, dir: Dir, pad: f64) -> Option<(f64, f64)> {
    let w = m + 1;
    let c00 = net[0].truncate();
    let c01 = net[m].truncate();
    let c10 = net[n * w].truncate();
    let c11 = net[n * w + m].truncate();
    let edges_u = (c01 - c00) + (c11 - c10);
    let edges_v = (c10 - c00) + (c11 - c01);
    // L runs along the iso-lines of the clipped parameter, so the distance to it varies with
    // that parameter. If those edges have collapsed (a pole) fall back to the line across
    // the other edges; if the whole region is a dot in the plane any line through the
    // origin is still a valid (if weak) clip.
    let (iso, across) = match dir {
        Dir::U => (edges_v, edges_u),
        Dir::V => (edges_u, edges_v),
    };
    let floor = 64.0 * pad;
    let normal = if iso.length() > floor {
        iso.perp().normalize()
    } else if across.length() > floor {
        across.normalize()
    } else {
        DVec2::X
    };
    let (columns, rows) = match dir {
        Dir::U => (m + 1, n + 1),
        Dir::V => (n + 1, m + 1),
    };
    if columns <= 16 {
        column_hull::<16>(net, w, dir, columns, rows, normal, pad)
    } else {
        column_hull::<{ crate::MAX_DEGREE + 1 }>(net, w, dir, columns, rows, normal, pad)
    }
}

/// The hull–axis interval of the distances to the line with unit `normal`, per column of the
/// net (columns along the clipped direction), in arrays of `N ≥ columns` (small for the
/// common degrees, so that they cost nothing to initialise).
fn column_hull<const N: usize>(
    net: &[DVec3],
    w: usize,
    dir: Dir,
    columns: usize,
    rows: usize,
    normal: DVec2,
    pad: f64,
) -> Option<(f64, f64)> {
    let mut lo = [0.0f64; N];
    let mut hi = [0.0f64; N];
    for c in 0..columns {
        let (mut l, mut h) = (f64::INFINITY, f64::NEG_INFINITY);
        for r in 0..rows {
            let p = match dir {
                Dir::U => net[r * w + c],
                Dir::V => net[c * w + r],
            };
            let e = normal.x * p.x + normal.y * p.y;
            // Plain comparisons: f64::min/max pay for NaN handling, and nothing here is NaN
            // (non-finite patches are rejected up front).
            if e < l {
                l = e;
            }
            if e > h {
                h = e;
            }
        }
        lo[c] = l - pad;
        hi[c] = h + pad;
    }
    hull_axis_interval(&lo[..columns], &hi[..columns])
}

/// The interval of the x axis covered by the convex hull of the points (k/K, lo[k]) and
/// (k/K, hi[k]), k = 0..=K.
///
/// Since hi[k] ≥ lo[k], the hull's boundary is the lower chain through lo points, the upper
/// chain through hi points, and the vertical segments at x = 0 and x = 1. Its intersection
/// with the axis is a segment whose ends lie on that boundary, and every chain edge is a
/// segment between two lo (or two hi) points, all of which lie in the hull; so the extremes
/// over the axis crossings of those segments and of the columns that straddle the axis are
/// exact.
fn hull_axis_interval(lo: &[f64], hi: &[f64]) -> Option<(f64, f64)> {
    let last = lo.len() - 1;
    if last == 0 {
        return (lo[0] <= 0.0 && hi[0] >= 0.0).then_some((0.0, 1.0));
    }
    let step = 1.0 / last as f64;
    let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
    // Columns that straddle the axis: the end columns' vertical segments, and any interior
    // vertex lying exactly on the axis (which no strict sign change would find).
    for k in 0..=last {
        if lo[k] <= 0.0 && hi[k] >= 0.0 {
            let x = step * k as f64;
            a = if x < a { x } else { a };
            b = if x > b { x } else { b };
        }
    }
    for chain in [lo, hi] {
        for j in 0..last {
            let s = chain[j];
            for k in j + 1..=last {
                let r = chain[k];
                if (s < 0.0 && r > 0.0) || (s > 0.0 && r < 0.0) {
                    let c = step * (j as f64 + (k - j) as f64 * (s / (s - r)));
                    a = if c < a { c } else { a };
                    b = if c > b { c } else { b };
                }
            }
        }
    }
    (a <= b).then_some((a.max(0.0), b.min(1.0)))
}

impl PatchIntersector for ClippingIntersector {
    fn intersect(&self, ray: &Ray, work: &mut Work) -> Option<PatchHit> {
        self.search(ray, false, work)
    }

    fn intersect_p(&self, ray: &Ray, work: &mut Work) -> bool {
        self.search(ray, true, work).is_some()
    }

    fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn bytes(&self) -> usize {
        std::mem::size_of::<Self>() + self.patch.heap_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DEFAULT_TOLERANCE;

    /// A small deterministic generator (SplitMix64), so that tests need no dependency.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }

        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }

        fn unit(&mut self) -> DVec3 {
            loop {
                let p = DVec3::new(
                    self.range(-1.0, 1.0),
                    self.range(-1.0, 1.0),
                    self.range(-1.0, 1.0),
                );
                let l = p.length();
                if l > 0.1 && l <= 1.0 {
                    return p / l;
                }
            }
        }
    }

    /// z = x² + y² over [−1, 1]², exactly: x = 2u − 1 and y = 2v − 1 are linear, and the
    /// cubic Bernstein coefficients of (2u − 1)² are (1, −1/3, −1/3, 1) (by blossoming).
    fn paraboloid() -> BezierPatch {
        let square = [1.0, -1.0 / 3.0, -1.0 / 3.0, 1.0];
        BezierPatch::from_fn(3, 3, |i, j| {
            DVec3::new(
                -1.0 + 2.0 * j as f64 / 3.0,
                -1.0 + 2.0 * i as f64 / 3.0,
                square[i] + square[j],
            )
        })
    }

    /// The closest t ≥ t_min at which the ray meets z = x² + y² within |x|, |y| ≤ 1.
    fn paraboloid_t(ray: &Ray) -> Option<f64> {
        let (o, d) = (ray.origin, ray.dir);
        let a = d.x * d.x + d.y * d.y;
        let b = 2.0 * (o.x * d.x + o.y * d.y) - d.z;
        let c = o.x * o.x + o.y * o.y - o.z;
        let mut roots = [f64::NAN; 2];
        if a.abs() < 1e-300 {
            roots[0] = -c / b;
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 {
                return None;
            }
            // The stable form: no cancellation between −b and √disc.
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            roots = [q / a, c / q];
        }
        roots.sort_by(|x, y| x.partial_cmp(y).unwrap_or(std::cmp::Ordering::Equal));
        roots.into_iter().find(|&t| {
            let p = ray.at(t);
            t >= ray.t_min && t <= ray.t_max && p.x.abs() <= 1.0 && p.y.abs() <= 1.0
        })
    }

    /// A wave across u: S(u, v) = (u, v, h(u)) with h(u) = 4.5·u(1 − u)(1 − 2u), whose
    /// cubic control values are (0, 1.5, −1.5, 0). A ray along x at height z meets it up to
    /// three times.
    fn wave() -> BezierPatch {
        let h = [0.0, 1.5, -1.5, 0.0];
        BezierPatch::from_fn(3, 3, |i, j| {
            DVec3::new(j as f64 / 3.0, i as f64 / 3.0, h[j])
        })
    }

    fn wave_height(u: f64) -> f64 {
        4.5 * u * (1.0 - u) * (1.0 - 2.0 * u)
    }

    /// All u in [0, 1] with h(u) = z, by bisection on a fine grid (an f64 reference).
    fn wave_roots(z: f64) -> Vec<f64> {
        let f = |u: f64| wave_height(u) - z;
        let steps = 1000;
        let mut roots = Vec::new();
        for k in 0..steps {
            let (mut a, mut b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
            if f(a) == 0.0 {
                roots.push(a);
                continue;
            }
            if f(a).signum() == f(b).signum() {
                continue;
            }
            for _ in 0..200 {
                let mid = 0.5 * (a + b);
                if f(mid).signum() == f(a).signum() {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            roots.push(0.5 * (a + b));
        }
        roots
    }

    fn check_hit(hit: &PatchHit, patch: &BezierPatch, ray: &Ray) {
        assert!(hit.t.is_finite() && hit.normal.is_finite() && hit.point.is_finite());
        assert!((hit.normal.length() - 1.0).abs() < 1e-12);
        assert!((0.0..=1.0).contains(&hit.u) && (0.0..=1.0).contains(&hit.v));
        // The point is on the surface at (u, v) and on the ray at t.
        let diag = patch.bounds().diagonal();
        assert!((patch.eval(hit.u, hit.v) - hit.point).length() < 1e-7 * diag);
        assert!((ray.at(hit.t) - hit.point).length() < 1e-7 * diag);
    }

    #[test]
    fn flat_bilinear_patch() {
        // The square [0, 2] × [0, 1] in the plane z = 1, degree 1 × 1.
        let patch = BezierPatch::new(
            1,
            1,
            vec![
                DVec3::new(0.0, 0.0, 1.0),
                DVec3::new(2.0, 0.0, 1.0),
                DVec3::new(0.0, 1.0, 1.0),
                DVec3::new(2.0, 1.0, 1.0),
            ],
        );
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        let mut rng = Rng(1);
        let mut work = Work::default();
        for _ in 0..2000 {
            let target = DVec3::new(rng.range(-0.5, 2.5), rng.range(-0.5, 1.5), 1.0);
            let origin = DVec3::new(
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 0.9),
            );
            let ray = Ray::new(origin, target - origin);
            let inside = (0.0..=2.0).contains(&target.x) && (0.0..=1.0).contains(&target.y);
            let hit = clip.intersect(&ray, &mut work);
            assert_eq!(hit.is_some(), inside, "target {target:?}");
            assert_eq!(clip.intersect_p(&ray, &mut work), inside);
            if let Some(hit) = hit {
                check_hit(&hit, &patch, &ray);
                // The target is reached at t = 1.
                assert!((hit.t - 1.0).abs() < 1e-9, "t = {}", hit.t);
                assert!((hit.u - target.x / 2.0).abs() < 1e-9 && (hit.v - target.y).abs() < 1e-9);
                // Rays come from below: ∂S/∂u × ∂S/∂v = +z.
                assert!((hit.normal - DVec3::Z).length() < 1e-12);
            }
        }
        // A plane meets each ray once: no splitting is ever needed.
        assert_eq!(work.patches_split, 0);
        assert_eq!(work.cap_hits, 0);
    }

    #[test]
    fn paraboloid_against_quadratic_formula() {
        let patch = paraboloid();
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        let mut rng = Rng(2);
        let mut work = Work::default();
        let mut hits = 0;
        let rays = 5000;
        for _ in 0..rays {
            let origin = 4.0 * rng.unit() + DVec3::new(0.0, 0.0, 1.0);
            let target = DVec3::new(
                rng.range(-1.2, 1.2),
                rng.range(-1.2, 1.2),
                rng.range(0.0, 2.0),
            );
            let ray = Ray::new(origin, (target - origin).normalize());
            let expected = paraboloid_t(&ray);
            let hit = clip.intersect(&ray, &mut work);
            match (expected, hit) {
                (Some(t), Some(hit)) => {
                    hits += 1;
                    check_hit(&hit, &patch, &ray);
                    assert!((hit.t - t).abs() <= 1e-8 * t.max(1.0), "t {} vs {t}", hit.t);
                }
                (None, None) => {}
                (e, h) => {
                    // Only within the tolerance of a silhouette or of the boundary.
                    let t = e.or(h.map(|h| h.t)).unwrap();
                    let p = ray.at(t);
                    let near_edge = 1.0 - p.x.abs().max(p.y.abs());
                    panic!("disagreement {e:?} vs {h:?} at {p:?} (edge distance {near_edge})");
                }
            }
        }
        assert!(hits > rays / 4, "only {hits} hits");
        // A transversal hit converges in a handful of clips.
        let per_ray = work.clip_iterations as f64 / rays as f64;
        assert!(per_ray < 20.0, "{per_ray} clips per ray");
        assert_eq!(work.cap_hits, 0);
    }

    #[test]
    fn paraboloid_meets_each_tolerance() {
        // kurbo style: the contract itself, for tolerances 0.1ⁱ.
        let patch = paraboloid();
        let diag = patch.bounds().diagonal();
        let mut rng = Rng(3);
        for i in 2..=12 {
            let tolerance = 0.1f64.powi(i);
            let clip = ClippingIntersector::new(&patch, tolerance);
            for _ in 0..300 {
                let target = DVec3::new(rng.range(-0.9, 0.9), rng.range(-0.9, 0.9), 0.0);
                let target = DVec3::new(
                    target.x,
                    target.y,
                    target.x * target.x + target.y * target.y,
                );
                let origin =
                    target + 3.0 * DVec3::new(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), 1.0);
                let ray = Ray::new(origin, (target - origin).normalize());
                let t = paraboloid_t(&ray).unwrap();
                let hit = clip.intersect(&ray, &mut Work::default()).unwrap();
                // The contract: the point is on the surface and within tolerance · diagonal of
                // the ray; t is then off by at most that over the cosine of the incidence.
                let off_ray = (ray.at(hit.t) - hit.point).length();
                assert!(
                    off_ray <= tolerance * diag,
                    "tolerance {tolerance}: {off_ray}"
                );
                let cos = ray.dir.dot(hit.normal).abs();
                let err = (hit.t - t).abs();
                assert!(
                    err <= 1.01 * tolerance * diag / cos,
                    "tolerance {tolerance}: {err}"
                );
            }
        }
    }

    #[test]
    fn bowl_seen_from_the_side_has_two_roots_closest_wins() {
        let patch = paraboloid();
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        // Along +x at height 0.5 through y = 0.2: enters at x = −√(0.5 − 0.04), leaves at +.
        let x = (0.5f64 - 0.04).sqrt();
        for (origin, dir, expected) in [
            (DVec3::new(-3.0, 0.2, 0.5), DVec3::X, 3.0 - x),
            (DVec3::new(3.0, 0.2, 0.5), -DVec3::X, 3.0 - x),
            // From inside the bowl: only the far wall ahead.
            (DVec3::new(0.0, 0.2, 0.5), DVec3::X, x),
        ] {
            let ray = Ray::new(origin, dir);
            let hit = clip.intersect(&ray, &mut Work::default()).unwrap();
            assert!((hit.t - expected).abs() < 1e-9, "t {} vs {expected}", hit.t);
            // Past the first root with t_min: the second one.
            let beyond = ray.with_interval(expected + 1e-3, f64::INFINITY);
            if let Some(second) = clip.intersect(&beyond, &mut Work::default()) {
                assert!((second.t - (3.0 + x)).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn wave_closest_of_several_roots_wins() {
        let patch = wave();
        let diag = patch.bounds().diagonal();
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        let mut rng = Rng(4);
        let mut work = Work::default();
        let mut multiple = 0;
        for _ in 0..2000 {
            let z = rng.range(-0.45, 0.45);
            let y = rng.range(0.0, 1.0);
            let roots = wave_roots(z);
            if roots.len() > 1 {
                multiple += 1;
            }
            for (x0, dir) in [(-1.0, DVec3::X), (2.0, -DVec3::X)] {
                let ray = Ray::new(DVec3::new(x0, y, z), dir);
                let expected = if dir.x > 0.0 {
                    roots.first().map(|u| u - x0)
                } else {
                    roots.last().map(|u| x0 - u)
                };
                let hit = clip.intersect(&ray, &mut work);
                match (expected, hit) {
                    (Some(t), Some(hit)) => {
                        check_hit(&hit, &patch, &ray);
                        // Along x, the residual is |h(u) − z| ≈ |h′(u)|·|Δt|, and Newton
                        // stops at a residual of tolerance · diagonal.
                        let u = x0 + t * dir.x;
                        let slope = (wave_height(u + 1e-7) - wave_height(u - 1e-7)) / 2e-7;
                        let bound = 1e-12f64.max(1.01 * DEFAULT_TOLERANCE * diag / slope.abs());
                        assert!((hit.t - t).abs() < bound, "z {z}: t {} vs {t}", hit.t);
                    }
                    (None, None) => {}
                    // Only near the crests, where the ray is tangent.
                    (e, h) => {
                        let crest = 4.5 * 0.2113 * 0.7887 * 0.5774;
                        assert!((z.abs() - crest).abs() < 1e-3, "z {z}: {e:?} vs {h:?}");
                    }
                }
            }
        }
        assert!(multiple > 1000);
    }

    /// Checks a single-root claim on 4 000 random regions [u0, u1] × [v0, v1] of the wave,
    /// each seen along x by a ray at a random height z: wherever `claims_single_root`
    /// holds, at most one of the (bisected) roots h(u) = z lies in [u0, u1]; and neither
    /// answer is vacuous (more than 500 claims, more than 100 regions with several roots).
    fn check_single_root_claims(
        seed: u64,
        claims_single_root: impl Fn([f64; 4], &RayFrame) -> bool,
    ) {
        let mut rng = Rng(seed);
        let (mut single, mut several) = (0, 0);
        for _ in 0..4000 {
            let z = rng.range(-0.45, 0.45);
            let y = rng.range(0.0, 1.0);
            let (ua, ub) = (rng.next(), rng.next());
            let (u0, u1) = (ua.min(ub), ua.max(ub));
            let v0 = rng.range(0.0, y);
            let v1 = rng.range(y, 1.0);
            let frame = RayFrame::new(&Ray::new(DVec3::new(-1.0, y, z), DVec3::X)).unwrap();
            let inside = wave_roots(z)
                .into_iter()
                .filter(|u| (u0..=u1).contains(u))
                .count();
            if claims_single_root([u0, u1, v0, v1], &frame) {
                single += 1;
                assert!(inside <= 1, "z {z}, u in [{u0}, {u1}]: {inside} roots");
            } else if inside > 1 {
                several += 1;
            }
        }
        assert!(
            single > 500 && several > 100,
            "{single} single, {several} several"
        );
    }

    #[test]
    fn single_root_regions_hold_at_most_one_root() {
        // Sub-regions of the wave's net, restricted in the ray frame.
        let patch = wave();
        check_single_root_claims(11, |[u0, u1, v0, v1], frame| {
            let mut net: Vec<DVec3> = patch.points().iter().map(|p| frame.project(*p)).collect();
            restrict(&mut net, 3, 3, Dir::U, u0, u1);
            restrict(&mut net, 3, 3, Dir::V, v0, v1);
            single_root(&net, 3, 3, 0.0)
        });
    }

    /// The renderer's pieces of the teapot: every patch halved three times (64 per patch).
    fn teapot_pieces() -> Vec<BezierPatch> {
        let patches =
            crate::parse_bpt(include_str!("../../../../assets/teapot.bpt"), "teapot.bpt").unwrap();
        patches
            .iter()
            .flat_map(|p| {
                let mut grid = vec![p.clone()];
                for level in 0..3 {
                    grid = BezierPatch::halve_grid(&grid, 1 << level);
                }
                grid
            })
            .collect()
    }

    /// The full search without the pretest.
    fn search_without_pretest(
        clip: &ClippingIntersector,
        frame: &RayFrame,
        work: &mut Work,
    ) -> Option<NewtonRoot> {
        clip.search_inline::<16>(frame, false, false, work)
    }

    #[test]
    fn pretest_never_rejects_a_piece_with_a_root() {
        // Rays through a point of the piece from every direction (grazing ones included),
        // from near and far, with the point at either end of the interval: never a miss;
        // where the pretest finds the piece's only root, it is that point.
        let pieces = teapot_pieces();
        let mut rng = Rng(21);
        let (mut hits, mut clipped) = (0, 0);
        for piece in pieces.iter().step_by(3) {
            let clip = ClippingIntersector::new(piece, DEFAULT_TOLERANCE);
            let diag = piece.bounds().diagonal();
            for _ in 0..12 {
                let (u, v) = (rng.next(), rng.next());
                let target = piece.eval(u, v);
                let dir = rng.unit();
                let distance = diag * 10f64.powf(rng.range(-2.0, 3.0));
                let ray = Ray::new(target - distance * dir, dir);
                let transversal = piece.normal(u, v).dot(dir).abs() > 0.3;
                for (k, ray) in [
                    ray,
                    ray.with_interval(0.0, distance),
                    ray.with_interval(distance, 1e300),
                ]
                .into_iter()
                .enumerate()
                {
                    let counted = (k == 0 && transversal) as u32;
                    let frame = RayFrame::new(&ray).unwrap();
                    let mut work = Work::default();
                    match clip.pretest(&frame, None, &mut work) {
                        Pretested::Miss => panic!("{ray:?} through S({u}, {v}) rejected"),
                        Pretested::Hit(root) => {
                            hits += counted;
                            // The root lies within the tolerance of the ray, so it is the
                            // target up to that over the sine of the incidence angle.
                            let cos = root.cos_incidence.abs();
                            let slack = 1e-8 * diag / cos.max(1e-3);
                            assert!(
                                (root.point - target).length() <= slack,
                                "{ray:?}: root {root:?}, target S({u}, {v}) = {target}"
                            );
                        }
                        Pretested::Clip { .. } => clipped += counted,
                    }
                }
            }
        }
        // Most transversal rays through a piece are decided by the pretest (measured: 4 280
        // hits, 1 393 clipped).
        assert!(hits > 2 * clipped, "{hits} hits, {clipped} clipped");
    }

    #[test]
    fn pretest_rejects_most_misses_and_only_misses() {
        // Rays aimed at points beside a piece (offset along the normal, or past an edge):
        // whatever the pretest rejects, the full search finds no root for either; and it
        // rejects most of what the search misses.
        let pieces = teapot_pieces();
        let mut rng = Rng(22);
        let (mut misses, mut rejected, mut net_box) = (0, 0, 0);
        for piece in pieces.iter().step_by(3) {
            let clip = ClippingIntersector::new(piece, DEFAULT_TOLERANCE);
            let diag = piece.bounds().diagonal();
            for _ in 0..12 {
                let (u, v) = (rng.range(-0.3, 1.3), rng.range(-0.3, 1.3));
                let (u, v) = (u.clamp(0.0, 1.0), v.clamp(0.0, 1.0));
                let offset = rng.range(-0.3, 0.3) * diag * piece.normal(u, v)
                    + rng.range(-0.3, 0.3) * diag * rng.unit();
                let target = piece.eval(u, v) + offset;
                let dir = rng.unit();
                let distance = diag * 10f64.powf(rng.range(-1.0, 3.0));
                let ray = Ray::new(target - distance * dir, dir);
                let frame = RayFrame::new(&ray).unwrap();
                let mut work = Work::default();
                let found = search_without_pretest(&clip, &frame, &mut work);
                // The search's first step rejects by the box of the whole projected net.
                let by_net_box =
                    found.is_none() && work.clip_iterations + work.newton_iterations == 0;
                let pretested = clip.pretest(&frame, None, &mut work);
                if matches!(pretested, Pretested::Miss) {
                    rejected += 1;
                    assert!(found.is_none(), "{ray:?} rejected, but {found:?}");
                }
                misses += found.is_none() as u32;
                net_box += by_net_box as u32;
            }
        }
        // More than the box of the whole projected net, which costs the projection
        // (measured: 4 712 of 6 157 misses, 4 074 by the net's box).
        assert!(
            misses > 1000 && rejected > net_box,
            "{rejected} of {misses} misses rejected, {net_box} by the net's box"
        );
    }

    #[test]
    fn pretest_cone_regions_hold_at_most_one_root() {
        // Pieces of the wave, as the renderer's pieces are cut: the pretest's cone test.
        let patch = wave();
        check_single_root_claims(23, |[u0, u1, v0, v1], frame| {
            Pretest::new(&patch.sub_patch(u0, u1, v0, v1)).single_root(frame)
        });
        // No cone at a collapsed edge.
        let frame = RayFrame::new(&Ray::new(DVec3::new(0.1, 0.2, 5.0), -DVec3::Z)).unwrap();
        assert!(!Pretest::new(&dome()).single_root(&frame));
    }

    #[test]
    fn single_root_rejects_a_collapsed_edge() {
        // At a pole the derivative across it vanishes, so no cone bound excludes zero.
        let frame = RayFrame::new(&Ray::new(DVec3::new(0.1, 0.2, 5.0), -DVec3::Z)).unwrap();
        let net: Vec<DVec3> = dome().points().iter().map(|p| frame.project(*p)).collect();
        assert!(!single_root(&net, 3, 3, 0.0));
    }

    /// A ray from above (tilted at random) through `target`, its hit on `clip`, and a ray
    /// leaving that hit as the renderer spawns one: from the hit point offset by its error
    /// bound along the normal to the side the first ray came from (pbrt's offset), in a
    /// direction tilted at random away from the surface.
    fn hit_and_leaving_ray(
        clip: &ClippingIntersector,
        target: DVec3,
        rng: &mut Rng,
    ) -> Option<(Ray, PatchHit, Ray)> {
        let tilt = DVec3::new(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), 0.0);
        let origin = target + 2.0 * (DVec3::Z + tilt);
        let inward = Ray::new(origin, target - origin);
        let hit = clip.intersect(&inward, &mut Work::default())?;
        let side = if hit.normal.dot(inward.dir) < 0.0 {
            hit.normal
        } else {
            -hit.normal
        };
        let offset = hit.error.dot(side.abs()) * side;
        let tilt = DVec3::new(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), 0.0);
        let leaving = Ray::new(hit.point + offset, side + tilt);
        Some((inward, hit, leaving))
    }

    /// Rays leaving a cap from their hits (offset by the hit's error bound along the normal,
    /// as the renderer spawns them) into the outer half-space, and rays whose hit lies
    /// beyond their t_max, meet nothing and need hardly any clip: a region's single root
    /// lies outside the interval (before the origin, or beyond t_max).
    #[test]
    fn roots_outside_the_interval_need_no_clips() {
        let patch = BezierPatch::from_fn(3, 3, |i, j| {
            let (x, y) = (j as f64 / 3.0, i as f64 / 3.0);
            DVec3::new(x, y, 1.0 - (x * x + 2.0 * y * y) / 2.0 + 0.3 * x * y)
        });
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        let mut rng = Rng(9);
        let mut tested = 0;
        let (mut clips, mut most) = ([0u64; 2], 0);
        for _ in 0..300 {
            let target = patch.eval(rng.range(0.05, 0.95), rng.range(0.05, 0.95));
            let Some((inward, hit, leaving)) = hit_and_leaving_ray(&clip, target, &mut rng) else {
                continue;
            };
            let short = inward.with_interval(0.0, 0.5 * hit.t);
            for (k, ray) in [leaving, short].into_iter().enumerate() {
                let mut work = Work::default();
                assert!(clip.intersect(&ray, &mut work).is_none(), "{ray:?}");
                clips[k] += work.clip_iterations;
                most = most.max(work.clip_iterations);
            }
            tested += 1;
        }
        assert!(tested > 250, "only {tested} hits");
        // Measured: 149 and 3 clips in all, at most 1 per ray (one clip where the whole
        // patch's cone test fails for the ray and a half passes it); 2 009 and 7, at most 8,
        // when Newton's root outside the interval was not used.
        assert!(
            clips[0] + clips[1] <= tested as u64 && most <= 2,
            "{clips:?}, {most}"
        );
    }

    /// Rays leaving the teapot's patches at grazing angles find where they meet the same
    /// patch again, on its concave parts, as the oracle on a fine split does
    /// ([`crate::test_util::assert_grazing_rays_meet_the_teapot_again`]).
    #[test]
    fn grazing_rays_leaving_a_patch_find_where_they_meet_it_again() {
        let pieces: Vec<ClippingIntersector> = crate::test_util::load_asset("teapot")
            .iter()
            .map(|p| ClippingIntersector::new(p, DEFAULT_TOLERANCE))
            .collect();
        crate::test_util::assert_grazing_rays_meet_the_teapot_again(
            |patch, ray| {
                let frame = RayFrame::new(ray)?;
                pieces[patch].intersect_in_frame(&frame, false, &mut Work::default())
            },
            |patch, ray, leaving| {
                let frame = RayFrame::new(ray)?;
                let work = &mut Work::default();
                let hit =
                    pieces[patch].intersect_in_frame_leaving(&frame, Some(leaving), false, work);
                hit.map(|h| h.t)
            },
        );
    }

    /// Rays leaving a piece of a cap (a 64th, as the renderer cuts patches) from their
    /// hits, told the point they leave, need no Newton where the piece's cone test holds
    /// (nearly always for a piece this small) and find what they find without it: nothing,
    /// the piece being convex toward them.
    #[test]
    fn leaving_rays_skip_their_own_piece() {
        let cap = BezierPatch::from_fn(3, 3, |i, j| {
            let (x, y) = (j as f64 / 3.0, i as f64 / 3.0);
            DVec3::new(x, y, 1.0 - (x * x + 2.0 * y * y) / 2.0 + 0.3 * x * y)
        });
        let mut pieces = vec![cap];
        for level in 0..3 {
            pieces = BezierPatch::halve_grid(&pieces, 1 << level);
        }
        let mut rng = Rng(21);
        let (mut tested, mut told_newton, mut plain_newton, mut skipped) = (0, 0, 0, 0);
        for piece in &pieces {
            let clip = ClippingIntersector::new(piece, DEFAULT_TOLERANCE);
            for _ in 0..10 {
                let target = piece.eval(rng.range(0.05, 0.95), rng.range(0.05, 0.95));
                let Some((_, hit, leaving)) = hit_and_leaving_ray(&clip, target, &mut rng) else {
                    continue;
                };
                let frame = RayFrame::new(&leaving).unwrap();
                let point = LeavingPoint {
                    u: hit.u,
                    v: hit.v,
                    cos_incidence: hit.normal.dot(leaving.dir) / leaving.dir.length(),
                };
                let (mut told, mut plain) = (Work::default(), Work::default());
                let with = clip.intersect_in_frame_leaving(&frame, Some(&point), false, &mut told);
                let without = clip.intersect_in_frame(&frame, false, &mut plain);
                assert_eq!(with, without, "{leaving:?}");
                assert!(with.is_none(), "{leaving:?}");
                told_newton += told.newton_iterations;
                plain_newton += plain.newton_iterations;
                skipped += u32::from(told.newton_iterations == 0);
                tested += 1;
            }
        }
        // Measured: all 640 skip, 0 against 2 131 evaluations of S.
        assert!(tested > 500, "only {tested} hits");
        assert!(10 * skipped >= 9 * tested, "{skipped} of {tested}");
        assert!(
            10 * told_newton < plain_newton,
            "{told_newton} vs {plain_newton}"
        );
    }

    #[test]
    fn grazing_rays_are_bounded() {
        let patch = paraboloid();
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        let mut rng = Rng(5);
        let mut worst = 0;
        for _ in 0..500 {
            // Tangent at (0, y₀, y₀²) along x (a double root), nudged by up to 1e-9.
            let y0 = rng.range(-0.9, 0.9);
            let z = y0 * y0 + rng.range(-1e-9, 1e-9);
            for ray in [
                Ray::new(DVec3::new(-3.0, y0, z), DVec3::X),
                // Along the surface's boundary curve x = 1 (a patch edge).
                Ray::new(
                    DVec3::new(1.0, -3.0, 1.0 + y0 * y0),
                    DVec3::new(0.0, 1.0, 0.0),
                ),
            ] {
                let mut work = Work::default();
                if let Some(hit) = clip.intersect(&ray, &mut work) {
                    assert!(hit.t.is_finite() && hit.normal.is_finite());
                    // Wherever it reports a hit, the point is near the ray.
                    assert!((ray.at(hit.t) - hit.point).length() < 1e-6);
                }
                assert!(work.clip_iterations <= MAX_CLIP_ITERATIONS);
                worst = worst.max(work.clip_iterations);
            }
        }
        assert!(worst <= MAX_CLIP_ITERATIONS);
    }

    #[test]
    fn rays_in_and_parallel_to_a_flat_patch() {
        let patch =
            BezierPatch::from_fn(3, 3, |i, j| DVec3::new(j as f64 / 3.0, i as f64 / 3.0, 0.0));
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        let mut work = Work::default();
        // Parallel, above: never hits.
        let above = Ray::new(DVec3::new(-1.0, 0.5, 0.1), DVec3::X);
        assert!(clip.intersect(&above, &mut work).is_none());
        // In the plane: the whole segment is a root; bounded work, and what is reported is
        // on the ray and near its entry.
        let mut work = Work::default();
        let inside = Ray::new(DVec3::new(-1.0, 0.5, 0.0), DVec3::new(1.0, 0.3, 0.0));
        if let Some(hit) = clip.intersect(&inside, &mut work) {
            assert!(hit.t.is_finite() && hit.normal.is_finite());
            assert!((inside.at(hit.t) - hit.point).length() < 1e-8);
        }
        assert!(work.clip_iterations <= MAX_CLIP_ITERATIONS);
    }

    /// A quarter of a dome whose first line (v = 0) is collapsed to the apex (0, 0, 1), like
    /// the teapot's lid knob: u runs around the axis, v outwards.
    fn dome() -> BezierPatch {
        BezierPatch::from_fn(3, 3, |i, j| {
            let r = i as f64 / 3.0;
            let angle = j as f64 / 3.0 * std::f64::consts::FRAC_PI_2;
            DVec3::new(r * angle.cos(), r * angle.sin(), 1.0 - r * r)
        })
    }

    #[test]
    fn degenerate_pole_is_hit_with_a_finite_normal() {
        let patch = dome();
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        // The dome is a cone at its apex (z falls by 1/9 over the first third of the radius
        // of the control net), and ∂S/∂u × ∂S/∂v points inwards (u turns counter-clockwise,
        // v runs outwards and down): every normal near the apex has z ≈ −0.94.
        let points_down = |n: DVec3| n.is_finite() && n.z < -0.9;
        for origin in [DVec3::new(0.0, 0.0, 5.0), DVec3::new(0.0, 0.0, -5.0)] {
            let ray = Ray::new(origin, -origin.normalize());
            let mut work = Work::default();
            let hit = clip
                .intersect(&ray, &mut work)
                .expect("ray through the pole");
            let expected = (1.0 - origin.z).abs();
            assert!((hit.t - expected).abs() < 1e-8, "t = {}", hit.t);
            assert!(hit.v < 1e-6, "v = {}", hit.v);
            assert!(points_down(hit.normal), "{:?}", hit.normal);
            assert_eq!(work.cap_hits, 0);
        }
        // Rays near the pole, from all around: hit, finite normal.
        let mut rng = Rng(6);
        for _ in 0..500 {
            let target = patch.eval(rng.next(), rng.range(0.0, 1e-4));
            let origin = target + 2.0 * DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 1.0);
            let ray = Ray::new(origin, target - origin);
            let hit = clip
                .intersect(&ray, &mut Work::default())
                .expect("near the pole");
            assert!((hit.t - 1.0).abs() < 1e-7, "t = {}", hit.t);
            assert!(points_down(hit.normal), "{:?}", hit.normal);
        }
    }

    #[test]
    fn teapot_poles() {
        let patches =
            crate::parse_bpt(include_str!("../../../../assets/teapot.bpt"), "teapot.bpt").unwrap();
        // 1-based 21–24: the lid knob, apex (0, 0, 3.15), outward normal +z; 29–32: the
        // bottom, centre (0, 0, 0), outward normal −z.
        for (range, origin, apex_z, up) in [(20..24, 5.0, 3.15, 1.0), (28..32, -5.0, 0.0, -1.0)] {
            for patch in &patches[range] {
                let clip = ClippingIntersector::new(patch, DEFAULT_TOLERANCE);
                let ray = Ray::new(DVec3::new(0.0, 0.0, origin), DVec3::new(0.0, 0.0, -up));
                let mut work = Work::default();
                let hit = clip.intersect(&ray, &mut work).expect("pole hit");
                assert!((hit.point.z - apex_z).abs() < 1e-8, "{:?}", hit.point);
                assert!(
                    hit.normal.is_finite() && hit.normal.z * up > 0.999,
                    "{:?}",
                    hit.normal
                );
                assert!(clip.intersect_p(&ray, &mut work));
                assert_eq!(work.cap_hits, 0);
            }
        }
    }

    #[test]
    fn invalid_input_never_panics() {
        let patch = paraboloid();
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        let mut work = Work::default();
        let o = DVec3::new(0.0, 0.0, 3.0);
        for ray in [
            Ray::new(o, DVec3::ZERO),
            Ray::new(o, DVec3::NAN),
            Ray::new(DVec3::NAN, -DVec3::Z),
            Ray::new(o, DVec3::new(f64::INFINITY, 0.0, -1.0)),
            Ray::new(o, -DVec3::Z).with_interval(1.0, 0.0),
            Ray::new(o, -DVec3::Z).with_interval(f64::NAN, 1.0),
            Ray::new(o, DVec3::new(1e-300, 0.0, -1e-300)),
        ] {
            assert!(clip.intersect(&ray, &mut work).is_none(), "{ray:?}");
            assert!(!clip.intersect_p(&ray, &mut work));
        }
        // A tiny direction is fine: t scales with 1/‖d‖.
        let hit = clip
            .intersect(&Ray::new(o, DVec3::new(0.0, 0.0, -1e-3)), &mut work)
            .unwrap();
        assert!((hit.t - 3000.0).abs() < 1e-5);
        // Zero-extent and non-finite patches: no hit, no NaN.
        let dot = BezierPatch::from_fn(3, 3, |_, _| DVec3::ZERO);
        let nan = BezierPatch::from_fn(3, 3, |i, j| DVec3::new(i as f64, j as f64, f64::NAN));
        for p in [dot, nan] {
            let clip = ClippingIntersector::new(&p, DEFAULT_TOLERANCE);
            assert!(clip.intersect(&Ray::new(o, -DVec3::Z), &mut work).is_none());
        }
        // Nonsense tolerances fall back to something usable.
        for tolerance in [f64::NAN, -1.0, 0.0, f64::INFINITY] {
            let clip = ClippingIntersector::new(&patch, tolerance);
            let hit = clip.intersect(&Ray::new(o, -DVec3::Z), &mut work).unwrap();
            assert!(
                (hit.t - 3.0).abs() < 1e-6,
                "tolerance {tolerance}: t {}",
                hit.t
            );
        }
    }

    #[test]
    fn intersect_p_agrees_and_respects_the_interval() {
        let patch = wave();
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        let ray = Ray::new(DVec3::new(-1.0, 0.5, 0.0), DVec3::X);
        // Roots at u = 0, 0.5, 1, i.e. t = 1, 1.5, 2.
        let hit = clip.intersect(&ray, &mut Work::default()).unwrap();
        assert!((hit.t - 1.0).abs() < 1e-9);
        let between = ray.with_interval(1.2, 1.4);
        assert!(clip.intersect(&between, &mut Work::default()).is_none());
        assert!(!clip.intersect_p(&between, &mut Work::default()));
        let middle = ray.with_interval(1.2, 1.7);
        assert!((clip.intersect(&middle, &mut Work::default()).unwrap().t - 1.5).abs() < 1e-9);
        assert!(clip.intersect_p(&middle, &mut Work::default()));
    }

    #[test]
    fn high_degree_patch_uses_the_shared_buffer() {
        // The paraboloid raised to degree 9 × 9 (100 points, beyond the inline buffers) by
        // evaluating it exactly: a polynomial of degree ≤ 9 is reproduced by its blossom, here
        // simply the same linear x, y and the quadratic z's degree-elevated coefficients.
        let k = 9;
        let square = |j: usize| {
            // Bernstein coefficients of (2u − 1)² in degree k: 1 − 4j/k + 4j(j − 1)/(k(k − 1)).
            let (j, k) = (j as f64, k as f64);
            1.0 - 4.0 * j / k + 4.0 * j * (j - 1.0) / (k * (k - 1.0))
        };
        let patch = BezierPatch::from_fn(k, k, |i, j| {
            DVec3::new(
                -1.0 + 2.0 * j as f64 / k as f64,
                -1.0 + 2.0 * i as f64 / k as f64,
                square(i) + square(j),
            )
        });
        assert!((patch.eval(0.3, 0.8) - paraboloid().eval(0.3, 0.8)).length() < 1e-14);
        let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
        let mut rng = Rng(7);
        for _ in 0..200 {
            let origin = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 3.0);
            let ray = Ray::new(
                origin,
                DVec3::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), -1.0),
            );
            let expected = paraboloid_t(&ray);
            let hit = clip.intersect(&ray, &mut Work::default());
            assert_eq!(expected.is_some(), hit.is_some());
            if let (Some(t), Some(hit)) = (expected, hit) {
                assert!((hit.t - t).abs() < 1e-8);
            }
        }
    }

    /// The hull–axis interval against brute force: x is in the hull ∩ axis exactly when the
    /// lower convex envelope of the lo points is ≤ 0 ≤ the upper envelope of the hi points.
    #[test]
    fn hull_axis_interval_matches_brute_force() {
        let mut rng = Rng(8);
        for _ in 0..3000 {
            let columns = 2 + (rng.next() * 6.0) as usize;
            let last = (columns - 1) as f64;
            let mut lo = vec![0.0; columns];
            let mut hi = vec![0.0; columns];
            for k in 0..columns {
                let (a, b) = (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                // Occasionally exactly zero, which only a straddle test catches.
                let a = if rng.next() < 0.05 { 0.0 } else { a + 0.6 };
                lo[k] = a.min(b + 0.6);
                hi[k] = a.max(b + 0.6);
            }
            let envelope = |x: f64, values: &[f64], lower: bool| {
                let mut best = if lower {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                };
                for j in 0..columns {
                    for k in j..columns {
                        let (xj, xk) = (j as f64 / last, k as f64 / last);
                        if x < xj || x > xk {
                            continue;
                        }
                        let y = if k == j {
                            values[j]
                        } else {
                            values[j] + (values[k] - values[j]) * (x - xj) / (xk - xj)
                        };
                        best = if lower { best.min(y) } else { best.max(y) };
                    }
                }
                best
            };
            let found = hull_axis_interval(&lo, &hi);
            for step in 0..=200 {
                let x = step as f64 / 200.0;
                let inside = envelope(x, &lo, true) <= 0.0 && envelope(x, &hi, false) >= 0.0;
                let claimed = found.is_some_and(|(a, b)| x >= a - 1e-12 && x <= b + 1e-12);
                if inside {
                    assert!(claimed, "x = {x} lost: {lo:?} {hi:?} -> {found:?}");
                } else if let Some((a, b)) = found {
                    // Not in the hull: only allowed within rounding of the interval's ends.
                    assert!(
                        x < a + 1e-9 || x > b - 1e-9 || !claimed,
                        "x = {x} wrongly kept: {lo:?} {hi:?} -> {found:?}"
                    );
                }
            }
            if let Some((a, b)) = found {
                // The ends themselves are in the hull (up to rounding).
                for x in [a, b] {
                    assert!(envelope(x, &lo, true) <= 1e-12 && envelope(x, &hi, false) >= -1e-12);
                }
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        /// On random bicubic patches, a ray aimed at a surface point S(u, v) from outside the
        /// patch's box hits at or before it (not grazing: |cos θ| > 0.1), and `intersect_p`
        /// agrees.
        #[test]
        fn aimed_rays_hit_at_or_before_their_target(
            coords in proptest::collection::vec(-1.0f64..1.0, 48),
            u in 0.0f64..1.0,
            v in 0.0f64..1.0,
            dx in -1.0f64..1.0,
            dy in -1.0f64..1.0,
            dz in -1.0f64..1.0,
        ) {
            let patch = BezierPatch::from_fn(3, 3, |i, j| {
                let k = 3 * (4 * i + j);
                DVec3::new(coords[k] + j as f64, coords[k + 1] + i as f64, coords[k + 2])
            });
            let d = DVec3::new(dx, dy, dz);
            proptest::prop_assume!(d.length() > 0.1);
            let dir = d.normalize();
            let target = patch.eval(u, v);
            let normal = patch.normal(u, v);
            proptest::prop_assume!(normal.dot(dir).abs() > 0.1);
            let origin = target - 10.0 * dir;
            let ray = Ray::new(origin, dir);
            let clip = ClippingIntersector::new(&patch, DEFAULT_TOLERANCE);
            let mut work = Work::default();
            let hit = clip.intersect(&ray, &mut work);
            proptest::prop_assert!(hit.is_some(), "missed its target");
            let hit = hit.unwrap();
            proptest::prop_assert!(hit.t <= 10.0 * (1.0 + 1e-7), "t = {}", hit.t);
            proptest::prop_assert!(hit.normal.is_finite() && hit.point.is_finite());
            proptest::prop_assert!(clip.intersect_p(&ray, &mut work));
            proptest::prop_assert!(clip.bounds().contains(hit.point));
        }
    }
}
