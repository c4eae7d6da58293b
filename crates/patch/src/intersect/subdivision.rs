//! Ray–patch intersection by recursive subdivision with pruning, finished by Newton's method
//! on the true surface.
//!
//! After pbrt-v4's `Curve::RecursiveIntersect` (Pharr, Jakob, Humphreys, *Physically Based
//! Rendering*, 4th ed., 2023, §6.7): the patch is split in halves in u and v down to a depth
//! chosen up front from a flatness bound (clamped); a sub-patch is skipped when the box of
//! its control net misses the ray or starts beyond the closest hit found so far; children
//! are visited nearer first. Unlike pbrt, everything a ray needs is built once, in
//! [`SubdivisionIntersector::new`], so that a ray does no splitting and no allocation:
//!
//! - f32 boxes (rounded outwards) of the inner nodes' control nets;
//! - for the leaves, the grid of their corner points and a radius r bounding the distance
//!   of each leaf from the bilinear patch of its corners; a leaf is tested in the ray-aligned
//!   frame (two planes through the ray, [`RayFrame`]): the trace of the ray must lie within r
//!   of the convex hull of the projected corners (a separating-axis test), which also yields
//!   Newton's start from the bilinear patch;
//! - per leaf, a cone of normals, which tells when a root may have a nearer twin in the same
//!   leaf (a fold of the surface seen along the ray).
//!
//! A leaf is finished by Newton iteration on the original patch ([`super::newton`]), so the
//! hit is exact to the tolerance whatever the depth. Memory: 11 KiB per bicubic patch at
//! depth 4 (351 KiB for the 32-patch teapot).
//!
//! **Crack-free.** Every box contains its sub-patch exactly (convex hull) and is padded by a
//! bound on the rounding of the splits, and the slab test never rejects a ray that touches a
//! box; the leaf test is conservative in the same way (r covers the flatness, the splits'
//! and the f32 rounding). So a ray through an edge shared by two patches reaches the leaves on
//! both sides, Newton converges there to a parameter on the edge up to rounding, and
//! [`super::newton::PARAM_SLACK`] accepts it on both sides. Tested by 100 000 rays from
//! inside a closed six-patch blob (half of them aimed at shared edges and corners).

use glam::{DVec2, DVec3};

use super::LeavingPoint;
use super::newton::{self, NewtonTolerance, ParamRegion, RayFrame};
use crate::{Aabb, BezierPatch, PatchHit, PatchIntersector, Ray, Work};

/// The shallowest tree: even a flat patch is split twice, so that every leaf's Newton start
/// is within a quarter of the patch from its root (a bilinear patch can meet a ray twice).
pub const MIN_DEPTH: u32 = 2;

/// The deepest cached tree. Newton, not the leaf's flatness, delivers the tolerance, so
/// deeper trees only buy better Newton starts at 4× the memory per level. Measured on the
/// tea set (random rays): depth 3 takes 105 KiB for the teapot and 17 Newton evaluations per
/// ray, depth 4 takes 351 KiB and 7.
pub const MAX_DEPTH: u32 = 4;

/// Leaf flatness, relative to the patch diagonal, that the depth aims for (the larger of it
/// and the tolerance): flat enough that Newton from the bilinear estimate converges in a few
/// steps. Every tea-set patch needs more than [`MAX_DEPTH`] levels for it, so all of them are
/// cached at depth 4; flatter patches stop earlier.
pub const LEAF_FLATNESS: f64 = 1e-3;

/// How far, in leaf sizes, Newton started on a leaf may wander beyond it. A root beyond
/// that belongs to a neighbouring leaf, which the ray also reaches.
pub const LEAF_MARGIN: f64 = 0.5;

/// Below this |cos θ| between the ray and the normal at a root (≈ 3° from tangent), a twin
/// is searched for whatever the leaf's normal cone says, in case the sampled normals miss a
/// narrow crease, and from every start (see `leaf_root`).
pub const MIN_TWIN_COS: f64 = 0.05;

/// Added to the half-angle of a leaf's sampled normal cone (radians, ≈ 3°), against normals
/// that turn between the samples.
const CONE_MARGIN: f64 = 0.05;

/// How many halvings below a leaf `leaf_misses` may go to prove that a ray misses it (at
/// most 4^levels pieces). Bench view, 1024×768: 3 levels prove 3 609 of the 6 021 misses
/// where Newton failed, 4 levels 4 520; callgrind (256×192 render loop) 2 347 → 2 314 →
/// 2 309 instructions per camera ray, 5 levels 2 308.
const MISS_PROOF_LEVELS: u32 = 4;

/// Newton steps on the bilinear patch of a leaf's corners for the start of Newton on the
/// patch (`leaf_start`). The bilinear patch differs from the leaf by its flatness (~1e-4 of
/// the patch size on the tea set), which the first step on the patch removes whatever the
/// start's own error below that: bench view 256×192, evaluations of S per camera ray with
/// 0 / 1 / 2 / 3 steps 1.42 / 1.177 / 1.178 / 1.179, instructions per camera ray with 1 / 2 /
/// 3 steps 2 275 / 2 288 / 2 309; shaded `scenes/teapot.toml --quick` (ambient occlusion
/// and shadow rays) 21 794 / 22 020 / 22 365 per pixel. The one workload measured where
/// more steps pay: rays from inside the closed blob of the accuracy battery, 4.72 / 3.75 /
/// 3.57 evaluations per ray.
const BILINEAR_START_STEPS: usize = 1;

const STACK_SIZE: usize = 3 * MAX_DEPTH as usize + 1;

/// One patch with its cached quadtree of sub-patch bounds.
#[derive(Clone, Debug)]
pub struct SubdivisionIntersector {
    patch: BezierPatch,
    tolerance: NewtonTolerance,
    /// [`PatchIntersector::bounds`].
    bounds: Aabb,
    depth: u32,
    /// Boxes of the inner nodes, level by level: level ℓ < depth holds 4^ℓ boxes, row-major
    /// over a 2^ℓ × 2^ℓ grid of sub-patches (row = v index, column = u index), starting at
    /// (4^ℓ − 1)/3. Stored in f32, rounded outwards, to halve the memory traffic of the
    /// traversal. Leaves have no box: they are tested in the ray frame (`leaf_start`).
    boxes: Vec<Box32>,
    /// The corners of the leaves: the (2^depth + 1)² surface points on the leaf grid, row
    /// by row (v index), as the leaves' control nets have them, rounded to f32 (the
    /// rounding is part of `leaf_radius`).
    corners: Vec<[f32; 3]>,
    /// Per leaf, a bound on the distance between the leaf and the bilinear patch of its
    /// corners (the control net's deviation from it, plus rounding), rounded up to f32.
    leaf_radius: Vec<f32>,
    /// Per leaf, a cone of normals over its Newton region (leaf ± half a leaf): unit axis
    /// and sin of the half-angle. A ray meets the surface twice nearby only across a fold,
    /// where the normal turns through the plane perpendicular to the ray; so a twin of a
    /// root is searched for only when the cone reaches that plane, |axis·d̂| ≤ sin(angle).
    /// The cone is estimated from normals sampled on a 5×5 grid over the region, its
    /// half-angle enlarged by half plus [`CONE_MARGIN`]; a half-angle beyond 90° is stored
    /// as sin = 2 (always).
    normal_cones: Vec<[f32; 4]>,
    /// Whether the cones are exact (bilinear patches), so that no crease can hide between
    /// the samples and [`MIN_TWIN_COS`] does not apply: a ray grazing a flat ground needs
    /// no twin search.
    exact_cones: bool,
    /// max |Pᵢⱼ| over the control points' coordinates, the scale of rounding errors.
    magnitude: f64,
}

/// An axis-aligned box in f32 whose bounds are rounded outwards from f64, so that it still
/// contains the f64 box it was made from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Box32 {
    min: [f32; 3],
    max: [f32; 3],
}

/// An f32 point in f64 (exact).
fn widen(p: [f32; 3]) -> DVec3 {
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

impl Box32 {
    /// The same box in f64 (exact).
    fn to_aabb(self) -> Aabb {
        Aabb::new(widen(self.min), widen(self.max))
    }

    fn enclosing(b: &Aabb) -> Self {
        let mut out = Self::default();
        for axis in 0..3 {
            out.min[axis] = f32_down(b.min[axis]);
            out.max[axis] = f32_up(b.max[axis]);
        }
        out
    }
}

/// The largest f32 ≤ x (x finite).
fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x {
        next_f32_toward_neg_inf(f)
    } else {
        f
    }
}

/// The smallest f32 ≥ x (x finite).
fn f32_up(x: f64) -> f32 {
    -f32_down(-x)
}

fn next_f32_toward_neg_inf(f: f32) -> f32 {
    if f.is_nan() || f == f32::NEG_INFINITY {
        return f;
    }
    if f == 0.0 {
        return -f32::from_bits(1);
    }
    let bits = f.to_bits();
    f32::from_bits(if f > 0.0 { bits - 1 } else { bits + 1 })
}

/// Whether all of `d` lie more than r beyond 0, compared squared as d² > r²·len2 (d are
/// projections onto a normal of squared length len2).
#[inline(always)]
fn beyond(d: [f64; 4], len2: f64, r2: f64) -> bool {
    let (lo, hi) = min_max(d);
    (lo > 0.0 && lo * lo > r2 * len2) || (hi < 0.0 && hi * hi > r2 * len2)
}

/// Whether every corner (x[c], y[c]) lies more than r beyond the line through the trace
/// (0, 0) normal to the edge or diagonal from corner a to corner b.
#[inline(always)]
fn separated_by_edge(x: &[f64; 4], y: &[f64; 4], a: usize, b: usize, r2: f64) -> bool {
    let (nx, ny) = (y[a] - y[b], x[b] - x[a]);
    let len2 = nx * nx + ny * ny;
    if len2.is_nan() || len2 == 0.0 {
        return false;
    }
    let d = [
        nx * x[0] + ny * y[0],
        nx * x[1] + ny * y[1],
        nx * x[2] + ny * y[2],
        nx * x[3] + ny * y[3],
    ];
    beyond(d, len2, r2)
}

/// Whether the trace (0, 0) lies strictly inside the triangle of corners (0, 1, 3) or
/// (0, 3, 2) of a leaf's projected corners (x[c], y[c]), and so in their hull, which no line
/// separates from it. The trace is left of the edge a → b where x_a·y_b − y_a·x_b > 0. Near an
/// edge, where the signs may round either way, the trace is far closer than the leaf radius
/// to the hull, so no edge test with margin r would separate it either.
#[inline(always)]
fn trace_in_corner_triangles(x: &[f64; 4], y: &[f64; 4]) -> bool {
    let cross = |a: usize, b: usize| x[a] * y[b] - y[a] * x[b];
    let (c01, c13, c32, c20, c03) = (
        cross(0, 1),
        cross(1, 3),
        cross(3, 2),
        cross(2, 0),
        cross(0, 3),
    );
    let same_sign =
        |a: f64, b: f64, c: f64| (a > 0.0 && b > 0.0 && c > 0.0) || (a < 0.0 && b < 0.0 && c < 0.0);
    same_sign(c01, c13, -c03) || same_sign(c03, c32, c20)
}

/// The smallest and largest of four values, NaN ignored (as `f64::min` and `f64::max` do,
/// but in one compare each).
#[inline(always)]
fn min_max(d: [f64; 4]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in d {
        lo = if x < lo { x } else { lo };
        hi = if x > hi { x } else { hi };
    }
    (lo, hi)
}

/// A pending sub-patch on the traversal stack.
#[derive(Clone, Copy, Debug, Default)]
struct Pending {
    level: u32,
    iu: u32,
    iv: u32,
    t_near: f64,
    /// For a leaf, the leaf-local Newton start from `leaf_start`.
    start: (f64, f64),
}

fn level_offset(level: u32) -> usize {
    ((1usize << (2 * level)) - 1) / 3
}

impl SubdivisionIntersector {
    /// Prepares `patch` for intersection at the relative `tolerance` (hit points within
    /// `tolerance · diagonal` of the ray; see [`crate::DEFAULT_TOLERANCE`]).
    pub fn new(patch: &BezierPatch, tolerance: f64) -> Self {
        Self::with_max_depth(patch, tolerance, MAX_DEPTH)
    }

    /// [`Self::new`] with the tree no deeper than `max_depth` (clamped to
    /// [`MIN_DEPTH`]..=[`MAX_DEPTH`]), for scenes of many patches that cannot afford
    /// 11 KiB and ~0.3 ms of preparation per bicubic patch at depth 4 (2.8 KiB at depth 3).
    /// The accuracy is the same at any depth; shallower trees cost more Newton iterations.
    pub fn with_max_depth(patch: &BezierPatch, tolerance: f64, max_depth: u32) -> Self {
        let depth = depth_for(patch, tolerance, max_depth.clamp(MIN_DEPTH, MAX_DEPTH));
        let magnitude = patch
            .points()
            .iter()
            .fold(0.0f64, |m, p| m.max(p.abs().max_element()));
        let levels = (patch.degree_u() + patch.degree_v()) as u32;
        let mut boxes = Vec::with_capacity(level_offset(depth));
        let mut nets = vec![patch.clone()];
        let mut pad = 0.0;
        for level in 0..=depth {
            // Each level of halving is one de Casteljau per direction: 3 operations per lerp,
            // m + n lerps deep, errors accumulating over the levels.
            pad = crate::gamma(3 * levels * (level + 1) + 1) * magnitude;
            if level == depth {
                break;
            }
            boxes.extend(
                nets.iter()
                    .map(|net| Box32::enclosing(&net.bounds().padded(pad))),
            );
            nets = BezierPatch::halve_grid(&nets, 1 << level);
        }
        let side = 1usize << depth;
        let (m, n) = (patch.degree_u(), patch.degree_v());
        let mut corners = vec![[0.0f32; 3]; (side + 1) * (side + 1)];
        let to_f32 = |p: DVec3| [p.x as f32, p.y as f32, p.z as f32];
        for iv in 0..side {
            for iu in 0..side {
                let net = &nets[iv * side + iu];
                corners[iv * (side + 1) + iu] = to_f32(net.point(0, 0));
                corners[iv * (side + 1) + iu + 1] = to_f32(net.point(0, m));
                corners[(iv + 1) * (side + 1) + iu] = to_f32(net.point(n, 0));
                corners[(iv + 1) * (side + 1) + iu + 1] = to_f32(net.point(n, m));
            }
        }
        // The bilinear patch of the four corners, degree-elevated, has control points at the
        // net's parameters; the leaf minus it is a Bézier patch whose control points are the
        // differences measured by `flatness`, so (convex hull) the surface is within that
        // distance of the bilinear patch. The corners shared with a neighbour may differ from
        // this leaf's own by rounding: pad by it, by the rounding of `flatness` itself, and by
        // the corners' rounding to f32 (half an f32 ulp per coordinate, ≤ ε_f32·|c|·√3/2).
        let corner_rounding = f32::EPSILON as f64 * magnitude;
        let leaf_radius = nets
            .iter()
            .map(|net| {
                f32_up(net.flatness() + 4.0 * pad + crate::gamma(8) * magnitude + corner_rounding)
            })
            .collect();
        // Normals on a grid of half-leaf spacing from half a leaf before the patch to half a
        // leaf beyond it (clamped to the patch), shared by the leaves whose regions overlap.
        // The samples include each region's corners; on a bilinear patch ∂S/∂u is linear in
        // v and ∂S/∂v in u, so the normal ∂S/∂u × ∂S/∂v is bilinear and every normal of the
        // region is a convex combination of the corners': the sampled cone is exact.
        let exact_cones = patch.degree_u() <= 1 && patch.degree_v() <= 1;
        let h = 1.0 / side as f64;
        let samples = 2 * side + 3;
        let at = |k: usize| ((k as f64 * 0.5 - 0.5) * h).clamp(0.0, 1.0);
        let grid: Vec<DVec3> = (0..samples * samples)
            .map(|k| patch.normal(at(k % samples), at(k / samples)))
            .collect();
        let mut normal_cones = Vec::with_capacity(side * side);
        for iv in 0..side {
            for iu in 0..side {
                // The leaf ± half a leaf: 5 × 5 samples.
                let mut normals = [DVec3::ZERO; 25];
                for (k, n) in normals.iter_mut().enumerate() {
                    *n = grid[(2 * iv + k / 5) * samples + 2 * iu + k % 5];
                }
                let axis = normals.iter().sum::<DVec3>().normalize_or_zero();
                // The widest angle from the axis, from the smallest cosine (one acos).
                let spread = normals
                    .iter()
                    .map(|n| n.dot(axis))
                    .fold(1.0f64, f64::min)
                    .clamp(-1.0, 1.0)
                    .acos();
                let angle = if exact_cones {
                    // Only the axis's rounding to f32: ≤ √3·2⁻²⁴ < 2e-7 radians.
                    spread + 2e-7
                } else {
                    1.5 * spread + CONE_MARGIN
                };
                let sin = if axis == DVec3::ZERO || angle >= std::f64::consts::FRAC_PI_2 {
                    2.0
                } else {
                    angle.sin()
                };
                normal_cones.push([axis.x as f32, axis.y as f32, axis.z as f32, f32_up(sin)]);
            }
        }
        // Hits may lie PARAM_SLACK beyond the patch (on its extension) and carry their
        // residual: pad the root box by both.
        let root = boxes[0].to_aabb();
        let tolerance = NewtonTolerance::new(patch, tolerance);
        let bounds = root.padded(tolerance.residual + newton::PARAM_SLACK * root.diagonal());
        Self {
            patch: patch.clone(),
            tolerance,
            bounds,
            depth,
            boxes,
            corners,
            leaf_radius,
            normal_cones,
            exact_cones,
            magnitude,
        }
    }

    /// The depth of the cached tree (leaves are 2^depth × 2^depth sub-patches).
    pub fn depth(&self) -> u32 {
        self.depth
    }

    pub fn patch(&self) -> &BezierPatch {
        &self.patch
    }

    fn node_box(&self, level: u32, iu: u32, iv: u32) -> &Box32 {
        let side = 1usize << level;
        &self.boxes[level_offset(level) + iv as usize * side + iu as usize]
    }

    /// The ray-frame test of a leaf, and a start for Newton.
    ///
    /// The leaf lies within its radius r of the bilinear patch of its corners, whose
    /// projection onto the plane across the ray lies in the convex hull of the projected
    /// corners. The ray can meet the leaf only if its trace (0, 0) is within r of that hull:
    /// the leaf is rejected when a separating line with margin r exists among the normals of
    /// the quad's four edges and two diagonals (which include every edge of the hull) and
    /// the two axes, or when the corners' t-range grown by r misses the interval. Rounding
    /// of the projection is covered by r's padding relative to the coordinates' magnitude,
    /// plus the ray origin's.
    ///
    /// Otherwise returns a lower bound on the leaf's t (for ordering and pruning) and the
    /// leaf-local (s, t) ∈ [0, 1]² where the bilinear patch's projection meets the ray's
    /// trace, approximately: [`BILINEAR_START_STEPS`] Newton steps on it from the centre,
    /// clamped to the leaf.
    #[inline]
    fn leaf_start(&self, frame: &RayFrame, iu: u32, iv: u32) -> Option<(f64, f64, f64)> {
        let side = 1usize << self.depth;
        let (iu, iv) = (iu as usize, iv as usize);
        let row = side + 1;
        let k = iv * row + iu;
        let r = self.leaf_radius[iv * side + iu] as f64 + crate::gamma(8) * frame.origin_magnitude;
        let r2 = r * r;
        // Corners 0 = (s, t) (0, 0), 1 = (1, 0), 2 = (0, 1), 3 = (1, 1), relative to the
        // origin; x and y are their distances to the ray's two planes (`RayFrame::project`).
        // Coordinates are computed only as far as the tests need them: half the leaves a ray
        // reaches under the renderer's BVH are rejected by x or y alone.
        // One bounds check for the four corners.
        let quad = self.corners.get(k..k + row + 2)?;
        let corner = |c: usize| widen(quad[c]) - frame.origin;
        let w = [corner(0), corner(1), corner(row), corner(row + 1)];
        let x = [
            frame.n1.dot(w[0]),
            frame.n1.dot(w[1]),
            frame.n1.dot(w[2]),
            frame.n1.dot(w[3]),
        ];
        if beyond(x, 1.0, r2) {
            return None;
        }
        let y = [
            frame.n2.dot(w[0]),
            frame.n2.dot(w[1]),
            frame.n2.dot(w[2]),
            frame.n2.dot(w[3]),
        ];
        if beyond(y, 1.0, r2) {
            return None;
        }
        // A trace in the hull needs no edge tests: they can only fail (as they do for most
        // leaves they reach, those the ray crosses).
        let in_hull = trace_in_corner_triangles(&x, &y);
        let separated = |a, b| !in_hull && separated_by_edge(&x, &y, a, b, r2);
        if separated(0, 1)
            || separated(1, 3)
            || separated(3, 2)
            || separated(2, 0)
            || separated(0, 3)
            || separated(1, 2)
        {
            return None;
        }
        let (t_lo, t_hi) = min_max([
            frame.t_axis.dot(w[0]),
            frame.t_axis.dot(w[1]),
            frame.t_axis.dot(w[2]),
            frame.t_axis.dot(w[3]),
        ]);
        let t_scale = frame.dir_length;
        if t_lo * t_scale > frame.t_max * t_scale + r || t_hi * t_scale < frame.t_min * t_scale - r
        {
            return None;
        }
        // B(s, t) = (1 − t)((1 − s)p₀ + s·p₁) + t((1 − s)p₂ + s·p₃) in the plane.
        let p = [
            DVec2::new(x[0], y[0]),
            DVec2::new(x[1], y[1]),
            DVec2::new(x[2], y[2]),
            DVec2::new(x[3], y[3]),
        ];
        let (mut s, mut t) = (0.5, 0.5);
        for _ in 0..BILINEAR_START_STEPS {
            let b = (1.0 - t) * ((1.0 - s) * p[0] + s * p[1]) + t * ((1.0 - s) * p[2] + s * p[3]);
            let bs = (1.0 - t) * (p[1] - p[0]) + t * (p[3] - p[2]);
            let bt = (1.0 - s) * (p[2] - p[0]) + s * (p[3] - p[1]);
            let det = bs.x * bt.y - bt.x * bs.y;
            let step_s = (-b.x * bt.y + b.y * bt.x) / det;
            let step_t = (-b.y * bs.x + b.x * bs.y) / det;
            if !(step_s.is_finite() && step_t.is_finite()) {
                break;
            }
            s = (s + step_s).clamp(0.0, 1.0);
            t = (t + step_t).clamp(0.0, 1.0);
        }
        Some(((t_lo - r / t_scale).max(frame.t_min), s, t))
    }

    /// Newton on the leaf (iu, iv): from the leaf-local `estimate` of [`Self::leaf_start`],
    /// then (while that fails) from its four quarter points, each confined to the leaf grown
    /// by [`LEAF_MARGIN`]; not from the quarter points when the estimate converged to a root
    /// outside the patch or the ray's interval and the ray crosses the region only once (by
    /// the normal cone), the common case of a secondary ray leaving its own surface
    /// (ambient-occlusion rays of the default scene: 9.15 → 4.12 evaluations of S per ray).
    ///
    /// Where the estimate converged to a root behind the ray's start and the ray may cross
    /// the region twice (a secondary ray leaving its surface at a grazing angle), a second
    /// root lies across a fold from the first: it is searched as a twin of that root
    /// ([`Self::twin`]) in the interval beyond it, not by the quarter-point restarts, which
    /// mostly converge back to the point the ray leaves. Default scene, shaded, 256×192 at
    /// 4 spp (`patchtrace bench scenes/teapot.toml --integrator shaded`): the restarts took
    /// 763 000 of the 1.73 M evaluations of S to find 150 roots in 38 290 such leaves, and
    /// missed 141 roots the twin search finds (up to 0.4 away along the ray: the far side of
    /// a concave part); deflated Newton from the model's start alone finds 138 of the 150 and
    /// the 141 (measured before the leaf starts were added for grazing rays). Evaluations per
    /// ray 2.08 → 1.21, render time −10 %. Tested against an oracle on a finer split by
    /// `grazing_rays_leaving_a_patch_find_where_they_meet_it_again`.
    ///
    /// A grazing root (where the leaf's normal cone reaches the plane perpendicular to the
    /// ray) may have a nearer twin on the other side of the fold where the ray touches the
    /// surface: deflated Newton ([`newton::refine_twin`]) from [`newton::twin_start`] looks
    /// for a root strictly before it, and, where that model is degenerate or the ray is
    /// nearly tangent (|cos θ| < [`MIN_TWIN_COS`]), so does deflated Newton from the leaf's
    /// centre and quarter points. Where the model puts the twin behind the root (its t ≥ the
    /// root's) there is no search: on the bench view (1024×768) that is 19 590 of 20 750
    /// searches and ~180 000 evaluations of S, none of which found a twin (all 95 twins came
    /// from searches where the model put the twin in front); with the model's start only
    /// skipped, 1.49 → 1.36 evaluations per camera ray, with the leaf starts too (after the
    /// other changes of this session) 1.177 → 1.122; images identical. Occlusion queries (`any_hit`) take the first root.
    ///
    /// The model alone finds nearly every twin, and the leaf starts cost ~35 evaluations of
    /// S when they fail, which they nearly always do: on the view of
    /// `scenes/bench-teapot.toml` (1024×768, 213 228 hits, 24 634 twin searches) the
    /// model finds 607 of the 623 twins that all starts find; the rule keeps 617 and a third
    /// of the evaluations (3.08 → 2.02 per ray). The six it loses have |cos θ| of 0.05–0.34
    /// and a relative depth error of 8e-4–2e-2.
    fn leaf_root(
        &self,
        frame: &RayFrame,
        iu: u32,
        iv: u32,
        estimate: (f64, f64),
        any_hit: bool,
        work: &mut Work,
    ) -> Option<newton::NewtonRoot> {
        let h = 1.0 / (1u32 << self.depth) as f64;
        let (u0, v0) = (iu as f64 * h, iv as f64 * h);
        let region = self.leaf_region(iu, iv, LEAF_MARGIN);
        let single_crossing = self.crossed_once(frame, iu, iv);
        // Where the ray crosses the region once, the root Newton converges to from the
        // estimate is the region's only one: if it lies outside the patch or the interval
        // (a ray leaving its own surface converges back to its origin; a ray grazing a flat
        // patch beyond its edge converges to the plane there), no other start can help.
        let start = (u0 + estimate.0 * h, v0 + estimate.1 * h);
        let first =
            newton::refine_anywhere(&self.patch, frame, &self.tolerance, start, &region, work);
        let restart = |work: &mut Work| {
            [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)]
                .into_iter()
                .find_map(|(a, b)| {
                    let start = (u0 + a * h, v0 + b * h);
                    newton::refine(&self.patch, frame, &self.tolerance, start, &region, work)
                })
        };
        let root = match first {
            Ok(found) => match found.accepted(frame) {
                Some(root) => root,
                None if single_crossing => return None,
                // Behind the ray's start, typically the surface a secondary ray leaves: a
                // root in the interval is the far side of a fold from it.
                None if found.t < frame.t_min => {
                    let after = frame.with_t_min(frame.t_min.max(found.t + self.same_root(&found)));
                    self.twin(
                        &after,
                        (iu, iv),
                        &found,
                        |twin| twin.t >= after.t_min && twin.t <= after.t_max,
                        work,
                    )?
                }
                None => restart(work)?,
            },
            // Newton failed: before restarting, try to prove the leaf holds no root.
            Err(_) if self.leaf_misses(frame, iu, iv) => return None,
            Err(_) => restart(work)?,
        };
        // Occlusion needs a root, not the nearest one.
        if any_hit || single_crossing && !self.creases_possible(root.cos_incidence) {
            return Some(root);
        }
        // Where the model puts the twin behind the root, no start has found one before it
        // (bench view, 1024×768: 18 668 such searches with the model's start, 145 334
        // evaluations of S, and 922 with the leaf starts too, 37 000 more: none found; the
        // 95 twins found all came from searches where the model put the twin in front).
        let before = frame.with_t_max(root.t - self.same_root(&root));
        self.twin(&before, (iu, iv), &root, |twin| twin.t < root.t, work)
            .or(Some(root))
    }

    /// How far apart in t two roots must be to count as two: the tolerance, and the
    /// rounding of t.
    #[inline]
    fn same_root(&self, root: &newton::NewtonRoot) -> f64 {
        self.tolerance.residual + 1e-12 * root.t.abs()
    }

    /// A second root of the ray on leaf (iu, iv), in `frame`'s interval, near a known root
    /// `known` (in the interval or not) across a fold: deflated Newton
    /// ([`newton::refine_twin`]) from the model's start ([`newton::twin_start`]) if the model
    /// puts the twin where `wanted` says one could be found, and, where that model is
    /// degenerate or the ray is nearly tangent (|cos θ| < [`MIN_TWIN_COS`]), from the leaf's
    /// centre and quarter points too; all within the leaf grown by twice [`LEAF_MARGIN`].
    fn twin(
        &self,
        frame: &RayFrame,
        (iu, iv): (u32, u32),
        known: &newton::NewtonRoot,
        wanted: impl Fn(&newton::TwinStart) -> bool,
        work: &mut Work,
    ) -> Option<newton::NewtonRoot> {
        let model = newton::twin_start(&self.patch, frame, known);
        if model.as_ref().is_some_and(|twin| !wanted(twin)) {
            return None;
        }
        let cos = known.cos_incidence.abs();
        let exhaustive = model.is_none() || cos.is_nan() || cos < MIN_TWIN_COS;
        let h = 1.0 / (1u32 << self.depth) as f64;
        let (u0, v0) = (iu as f64 * h, iv as f64 * h);
        let wide = self.leaf_region(iu, iv, 2.0 * LEAF_MARGIN);
        let leaf_starts = [
            (0.5, 0.5),
            (0.25, 0.25),
            (0.75, 0.25),
            (0.25, 0.75),
            (0.75, 0.75),
        ]
        .map(|(a, b)| (u0 + a * h, v0 + b * h));
        let leaf_starts = if exhaustive { &leaf_starts[..] } else { &[] };
        model
            .map(|twin| (twin.u, twin.v))
            .into_iter()
            .chain(leaf_starts.iter().copied())
            .find_map(|start| {
                newton::refine_twin(
                    &self.patch,
                    frame,
                    &self.tolerance,
                    known,
                    start,
                    &wide,
                    work,
                )
            })
    }

    /// Whether the ray provably misses leaf (iu, iv), by subdivision in the ray's frame: the
    /// patch's control net projected onto the frame's plane (n₁, n₂), halved down to the
    /// leaf (de Casteljau at ½, so that the pieces' parameter intervals are exact) and then
    /// up to [`MISS_PROOF_LEVELS`] further, pruning every piece whose projected net's box
    /// excludes the ray's trace (0, 0) by more than rounding (convex hull). True when every
    /// piece is pruned. Rounding: the projections n·(P − o) are bounded by √3·(max|P| +
    /// max|o|) < 2·(…) and carry ≤ 8 roundings with n's, and each halving adds ≤ 2 (a
    /// convex combination); the margin γ(4·levels + 8) · 2 · (max|P| + max|o|) covers them,
    /// as `leaf_start`'s radius covers the frame's own rounding. Bicubic patches only
    /// (others answer false).
    ///
    /// Where Newton from the leaf's start fails on a leaf the ray crosses twice (near a
    /// fold), the four restarts of `leaf_root` nearly always fail too: bench view
    /// 1024×768, 6 021 such leaves, 201 220 evaluations of S (19 % of all), 16 roots. The
    /// proof spares the restarts on 4 520 of them (1.36 → 1.18 evaluations per ray).
    fn leaf_misses(&self, frame: &RayFrame, iu: u32, iv: u32) -> bool {
        if self.patch.degree_u() != 3 || self.patch.degree_v() != 3 {
            return false;
        }
        let mut net = [[DVec2::ZERO; 4]; 4];
        for (k, p) in self.patch.points().iter().enumerate().take(16) {
            let w = *p - frame.origin;
            net[k / 4][k % 4] = DVec2::new(frame.n1.dot(w), frame.n2.dot(w));
        }
        for line in net.iter_mut() {
            *line = dyadic_piece(*line, iu, self.depth);
        }
        let mut net = transposed(net);
        for column in net.iter_mut() {
            *column = dyadic_piece(*column, iv, self.depth);
        }
        let margin = crate::gamma(4 * (self.depth + MISS_PROOF_LEVELS) + 8)
            * 2.0
            * (self.magnitude + frame.origin_magnitude);
        // Depth-first over the pieces; the stack holds at most 3 per level plus one.
        let mut stack = [([[DVec2::ZERO; 4]; 4], 0u32); 3 * MISS_PROOF_LEVELS as usize + 1];
        stack[0] = (net, 0);
        let mut len = 1;
        while len > 0 {
            len -= 1;
            let (net, level) = stack[len];
            let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
            for p in net.iter().flatten() {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
            if lo.x > margin || lo.y > margin || hi.x < -margin || hi.y < -margin {
                continue;
            }
            // min and max skip NaN, but NaN projections need a NaN control point, on which
            // Newton never converges either; an infinite one makes the margin infinite, and
            // nothing is pruned.
            if level == MISS_PROOF_LEVELS {
                return false;
            }
            for quarter in quarters(&net) {
                stack[len] = (quarter, level + 1);
                len += 1;
            }
        }
        true
    }

    /// Leaf (iu, iv) grown by `margin` leaf sizes: [`LEAF_MARGIN`] where Newton started on
    /// the leaf may go, twice that for a twin search.
    #[inline]
    fn leaf_region(&self, iu: u32, iv: u32, margin: f64) -> ParamRegion {
        let h = 1.0 / (1u32 << self.depth) as f64;
        let (u0, v0) = (iu as f64 * h, iv as f64 * h);
        ParamRegion::around(u0, u0 + h, v0, v0 + h, margin)
    }

    /// Whether the ray crosses the region of leaf (iu, iv) at most once: no normal of its
    /// cone is perpendicular to the ray.
    #[inline]
    fn crossed_once(&self, frame: &RayFrame, iu: u32, iv: u32) -> bool {
        let cone = self.normal_cones[iv as usize * (1usize << self.depth) + iu as usize];
        let axis = DVec3::new(cone[0] as f64, cone[1] as f64, cone[2] as f64);
        axis.dot(frame.t_axis).abs() * frame.dir_length > cone[3] as f64
    }

    /// Whether a crease the sampled normal cones miss may hide a second crossing near a root
    /// where the ray makes `cos_incidence` with the normal: the ray is nearly tangent there
    /// (|cos θ| < [`MIN_TWIN_COS`], or NaN at a pole, where the cross product vanishes) on a
    /// patch whose cones are not exact.
    #[inline]
    fn creases_possible(&self, cos_incidence: f64) -> bool {
        let cos = cos_incidence.abs();
        !self.exact_cones && (cos.is_nan() || cos < MIN_TWIN_COS)
    }

    /// The number of sub-patches at quadtree level `level` (clamped to the depth): 4^level.
    /// They are the primitives this patch contributes to an outer BVH, such as the
    /// renderer's (see [`Self::intersect_sub_patch`]).
    pub fn sub_patch_count(&self, level: u32) -> u32 {
        1 << (2 * level.min(self.depth))
    }

    /// A box containing sub-patch `index` of level `level` (clamped to the depth; row-major
    /// over the 2^level × 2^level grid, v index first). Inner levels have the cached box of
    /// the control net; a leaf has the box of its four corners grown by its radius, since the
    /// leaf lies within that radius of the bilinear patch of its corners, which lies in
    /// their convex hull.
    pub fn sub_patch_bounds(&self, level: u32, index: u32) -> Aabb {
        let level = level.min(self.depth);
        let side = 1usize << level;
        let (iu, iv) = (index as usize % side, index as usize / side);
        if level < self.depth {
            return self.node_box(level, iu as u32, iv as u32).to_aabb();
        }
        let k = iv * (side + 1) + iu;
        let corners = [k, k + 1, k + side + 1, k + side + 2].map(|c| widen(self.corners[c]));
        Aabb::from_points(&corners).padded(self.leaf_radius[index as usize] as f64)
    }

    /// The closest root of the ray (in `frame`) on sub-patch `index` of level `level`
    /// (clamped to the depth), or with `any_hit` any root, for callers that put sub-patches
    /// under their own BVH: this patch's traversal from that node down, with the same
    /// accuracy (Newton converges on the patch itself, to the tolerance) and the same
    /// guarantee that a ray meeting a leaf finds a root there or in a neighbouring leaf.
    /// Turn the closest root into a hit with [`Self::hit_from_root`].
    #[inline]
    pub fn intersect_sub_patch(
        &self,
        frame: &RayFrame,
        level: u32,
        index: u32,
        any_hit: bool,
        work: &mut Work,
    ) -> Option<newton::NewtonRoot> {
        self.intersect_sub_patch_after(frame, level, index, None, None, any_hit, work)
    }

    /// [`Self::intersect_sub_patch`] for a closest-hit search that has already found `known`
    /// on this patch, at t = the frame's t_max, and for a ray `leaving` a point of this patch:
    /// a leaf whose Newton region holds that root, or the point it leaves, and which the ray
    /// crosses only once there (by the leaf's normal cone, the rule of `leaf_root`; not where
    /// the ray is nearly tangent) has no other root, and is skipped without a test. The ray
    /// through a root near a leaf edge reaches the neighbouring leaf too, whose Newton would
    /// converge to the same root again; a ray leaving the surface from a point offset by its
    /// error bound crosses it there, just behind its origin, where Newton would converge
    /// and reject the root (default scene, shaded, `--quick`: 155 000 such leaf tests and
    /// 35 % of all evaluations of S). `known` and `leaving` are used on leaves (`level` at
    /// the tree's depth) only.
    #[inline]
    pub fn intersect_sub_patch_after(
        &self,
        frame: &RayFrame,
        level: u32,
        index: u32,
        known: Option<&newton::NewtonRoot>,
        leaving: Option<&LeavingPoint>,
        any_hit: bool,
        work: &mut Work,
    ) -> Option<newton::NewtonRoot> {
        let level = level.min(self.depth);
        let side = 1u32 << level;
        let (iu, iv) = (index % side, index / side);
        if level == self.depth {
            // The renderer's case: straight to the leaf, without the traversal's set-up.
            if (known.is_some() || leaving.is_some())
                && self.holds_only(frame, iu, iv, known, leaving)
            {
                return None;
            }
            return self.leaf(frame, iu, iv, any_hit, work);
        }
        self.traverse_from(frame, (level, iu, iv), any_hit, work)
    }

    /// Whether leaf (iu, iv) can hold no root but `known` or the crossing at `leaving` (see
    /// [`Self::intersect_sub_patch_after`]).
    fn holds_only(
        &self,
        frame: &RayFrame,
        iu: u32,
        iv: u32,
        known: Option<&newton::NewtonRoot>,
        leaving: Option<&LeavingPoint>,
    ) -> bool {
        let region = self.leaf_region(iu, iv, LEAF_MARGIN);
        let holds_known = known.is_some_and(|root| {
            region.contains(root.u, root.v) && !self.creases_possible(root.cos_incidence)
        });
        let holds_leaving =
            leaving.is_some_and(|p| p.lies_in(&region) && !self.creases_possible(p.cos_incidence));
        (holds_known || holds_leaving) && self.crossed_once(frame, iu, iv)
    }

    /// The root on leaf (iu, iv) ([`Self::leaf_start`], then [`Self::leaf_root`]), counted
    /// as one node visited.
    #[inline]
    fn leaf(
        &self,
        frame: &RayFrame,
        iu: u32,
        iv: u32,
        any_hit: bool,
        work: &mut Work,
    ) -> Option<newton::NewtonRoot> {
        work.nodes_visited += 1;
        let (_, s, t) = self.leaf_start(frame, iu, iv)?;
        self.leaf_root(frame, iu, iv, (s, t), any_hit, work)
    }

    /// The hit record of a root found by [`Self::intersect_sub_patch`].
    pub fn hit_from_root(&self, root: &newton::NewtonRoot) -> PatchHit {
        newton::hit_from_root(&self.patch, &self.tolerance, root)
    }

    /// [`PatchIntersector::intersect`] with the ray's frame computed by the caller, once per
    /// ray for all the patches it is tested against (`RayFrame::new(ray)`; the frame's
    /// interval is the ray's).
    pub fn intersect_in_frame(&self, frame: &RayFrame, work: &mut Work) -> Option<PatchHit> {
        self.traverse(frame, false, work)
    }

    /// [`PatchIntersector::intersect_p`] with the ray's frame computed by the caller.
    pub fn intersect_p_in_frame(&self, frame: &RayFrame, work: &mut Work) -> bool {
        self.traverse(frame, true, work).is_some()
    }

    /// The traversal shared by `intersect` and `intersect_p`.
    fn traverse(&self, frame: &RayFrame, any_hit: bool, work: &mut Work) -> Option<PatchHit> {
        self.traverse_from(frame, (0, 0, 0), any_hit, work)
            .map(|root| self.hit_from_root(&root))
    }

    /// The closest (or with `any_hit`, any) root on the subtree of node (level, iu, iv).
    fn traverse_from(
        &self,
        frame: &RayFrame,
        (level, iu, iv): (u32, u32, u32),
        any_hit: bool,
        work: &mut Work,
    ) -> Option<newton::NewtonRoot> {
        if level == self.depth {
            return self.leaf(frame, iu, iv, any_hit, work);
        }
        work.nodes_visited += 1;
        // Only inner nodes need it: the renderer's leaves under its own BVH never do.
        let inv_dir = frame.dir.recip();
        let t_near = slab(
            self.node_box(level, iu, iv),
            frame,
            inv_dir,
            frame.t_min,
            frame.t_max,
        )?;
        let mut stack = [Pending::default(); STACK_SIZE];
        stack[0] = Pending {
            level,
            iu,
            iv,
            t_near,
            start: (0.5, 0.5),
        };
        let mut len = 1;
        let mut closest: Option<newton::NewtonRoot> = None;
        let mut t_max = frame.t_max;
        while len > 0 {
            len -= 1;
            let node = stack[len];
            if node.t_near > t_max {
                continue;
            }
            if node.level == self.depth {
                let leaf_frame = frame.with_t_max(t_max);
                if let Some(root) =
                    self.leaf_root(&leaf_frame, node.iu, node.iv, node.start, any_hit, work)
                {
                    t_max = root.t;
                    closest = Some(root);
                    if any_hit {
                        break;
                    }
                }
                continue;
            }
            // Test the four children; push the hit ones farthest first so the nearest pops
            // first.
            let mut children = [(f64::INFINITY, 0u32, 0u32, (0.5, 0.5)); 4];
            let mut count = 0;
            let level = node.level + 1;
            for k in 0..4 {
                let iu = 2 * node.iu + (k & 1);
                let iv = 2 * node.iv + (k >> 1);
                work.nodes_visited += 1;
                let entry = if level == self.depth {
                    self.leaf_start(&frame.with_t_max(t_max), iu, iv)
                        .map(|(t, s, r)| (t, (s, r)))
                } else {
                    slab(
                        self.node_box(level, iu, iv),
                        frame,
                        inv_dir,
                        frame.t_min,
                        t_max,
                    )
                    .map(|t| (t, (0.5, 0.5)))
                };
                if let Some((t, start)) = entry {
                    children[count] = (t, iu, iv, start);
                    count += 1;
                }
            }
            // Insertion sort, farthest first (at most four entries).
            for i in 1..count {
                let mut j = i;
                while j > 0 && children[j - 1].0 < children[j].0 {
                    children.swap(j - 1, j);
                    j -= 1;
                }
            }
            for &(t_near, iu, iv, start) in children[..count].iter() {
                stack[len] = Pending {
                    level,
                    iu,
                    iv,
                    t_near,
                    start,
                };
                len += 1;
            }
        }
        closest
    }
}

/// The halves of the cubic with control points `c` on [0, ½] and [½, 1] (de Casteljau at ½).
#[inline]
fn halves(c: [DVec2; 4]) -> ([DVec2; 4], [DVec2; 4]) {
    let (ab, bc, cd) = (
        0.5 * (c[0] + c[1]),
        0.5 * (c[1] + c[2]),
        0.5 * (c[2] + c[3]),
    );
    let (abc, bcd) = (0.5 * (ab + bc), 0.5 * (bc + cd));
    let middle = 0.5 * (abc + bcd);
    ([c[0], ab, abc, middle], [middle, bcd, cd, c[3]])
}

/// The control points of piece `index` of the 2^depth equal pieces of the cubic with
/// control points `c`, by `depth` halvings (which keep the pieces' intervals exact).
fn dyadic_piece(mut c: [DVec2; 4], index: u32, depth: u32) -> [DVec2; 4] {
    for level in (0..depth).rev() {
        let (left, right) = halves(c);
        c = if (index >> level) & 1 == 1 {
            right
        } else {
            left
        };
    }
    c
}

/// A 4 × 4 net with lines and columns swapped.
fn transposed(net: [[DVec2; 4]; 4]) -> [[DVec2; 4]; 4] {
    std::array::from_fn(|j| std::array::from_fn(|i| net[i][j]))
}

/// The four quarters of a bicubic net: each line halved, then each column of the halves.
fn quarters(net: &[[DVec2; 4]; 4]) -> [[[DVec2; 4]; 4]; 4] {
    let mut left = [[DVec2::ZERO; 4]; 4];
    let mut right = [[DVec2::ZERO; 4]; 4];
    for (k, line) in net.iter().enumerate() {
        (left[k], right[k]) = halves(*line);
    }
    let split = |half: [[DVec2; 4]; 4]| {
        let mut a = [[DVec2::ZERO; 4]; 4];
        let mut b = [[DVec2::ZERO; 4]; 4];
        for (k, column) in transposed(half).iter().enumerate() {
            (a[k], b[k]) = halves(*column);
        }
        (a, b)
    };
    let ((a, b), (c, d)) = (split(left), split(right));
    [a, b, c, d]
}

/// The depth at which the leaves are flat to `max(tolerance, LEAF_FLATNESS) · diagonal`,
/// clamped to [`MIN_DEPTH`, `max_depth`].
///
/// Flatness bound (Filip, Magedson, Markot, "Surface algorithms using bounds on
/// derivatives", CAGD 1986): a patch deviates from the bilinear interpolant of its corners
/// by at most ⅛·(M_uu + 2·M_uv + M_vv), where M are bounds on the second partial
/// derivatives; for a Bézier patch M_uu ≤ m(m−1)·max‖Δ²_u P‖, M_uv ≤ mn·max‖Δ_uΔ_v P‖,
/// M_vv ≤ n(n−1)·max‖Δ²_v P‖ (differences of the control net). Halving both parameters
/// divides the bound by 4.
fn depth_for(patch: &BezierPatch, tolerance: f64, max_depth: u32) -> u32 {
    let (m, n) = (patch.degree_u(), patch.degree_v());
    let p = |i: usize, j: usize| patch.point(i, j);
    let mut d_uu = 0.0f64;
    let mut d_vv = 0.0f64;
    let mut d_uv = 0.0f64;
    for i in 0..=n {
        for j in 0..=m {
            if j + 2 <= m {
                d_uu = d_uu.max((p(i, j) - 2.0 * p(i, j + 1) + p(i, j + 2)).length());
            }
            if i + 2 <= n {
                d_vv = d_vv.max((p(i, j) - 2.0 * p(i + 1, j) + p(i + 2, j)).length());
            }
            if i < n && j < m {
                d_uv = d_uv.max((p(i, j) - p(i, j + 1) - p(i + 1, j) + p(i + 1, j + 1)).length());
            }
        }
    }
    let (mf, nf) = (m as f64, n as f64);
    let mut flatness =
        (mf * (mf - 1.0) * d_uu + 2.0 * mf * nf * d_uv + nf * (nf - 1.0) * d_vv) / 8.0;
    let tolerance = if tolerance.is_finite() {
        tolerance
    } else {
        0.0
    };
    let target = tolerance.max(LEAF_FLATNESS) * patch.bounds().diagonal();
    let mut depth = 0;
    while depth < max_depth && (depth < MIN_DEPTH || flatness > target) {
        flatness /= 4.0;
        depth += 1;
    }
    depth
}

/// The entry distance of the ray into `b` within [t0, t1], by the slab test with the far
/// distance scaled by 1 + 2γ₃ (as in [`Aabb::intersect_ray`]; `inv_dir` = 1/d per
/// component, ±∞ for zero components, computed once per traversal).
#[inline]
fn slab(b: &Box32, frame: &RayFrame, inv_dir: DVec3, mut t0: f64, mut t1: f64) -> Option<f64> {
    let scale = 1.0 + 2.0 * crate::gamma(3);
    for axis in 0..3 {
        let a = (b.min[axis] as f64 - frame.origin[axis]) * inv_dir[axis];
        let c = (b.max[axis] as f64 - frame.origin[axis]) * inv_dir[axis];
        // NaN is 0·∞: the direction is parallel to this slab and the origin lies on one of
        // its planes, so the ray is inside the slab for every t.
        let (near, far) = if a.is_nan() || c.is_nan() {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else if a <= c {
            (a, c)
        } else {
            (c, a)
        };
        t0 = t0.max(near);
        t1 = t1.min(far * scale);
    }
    (t0 <= t1).then_some(t0)
}

impl PatchIntersector for SubdivisionIntersector {
    fn intersect(&self, ray: &Ray, work: &mut Work) -> Option<PatchHit> {
        self.traverse(&RayFrame::new(ray)?, false, work)
    }

    fn intersect_p(&self, ray: &Ray, work: &mut Work) -> bool {
        RayFrame::new(ray).is_some_and(|frame| self.traverse(&frame, true, work).is_some())
    }

    fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.boxes.capacity() * std::mem::size_of::<Box32>()
            + self.corners.capacity() * std::mem::size_of::<[f32; 3]>()
            + self.leaf_radius.capacity() * std::mem::size_of::<f32>()
            + self.normal_cones.capacity() * std::mem::size_of::<[f32; 4]>()
            + self.patch.heap_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DEFAULT_TOLERANCE;

    fn sphere_octant() -> BezierPatch {
        // A rough dome over the unit square: z = 1 − (x² + y²)/2 sampled on the net.
        BezierPatch::from_fn(3, 3, |i, j| {
            let x = j as f64 / 3.0;
            let y = i as f64 / 3.0;
            DVec3::new(x, y, 1.0 - (x * x + y * y) / 2.0)
        })
    }

    #[test]
    fn tree_layout() {
        let s = SubdivisionIntersector::new(&sphere_octant(), 1e-9);
        assert!((MIN_DEPTH..=MAX_DEPTH).contains(&s.depth()));
        assert_eq!(s.boxes.len(), level_offset(s.depth()));
        // Children lie inside their parent (up to the padding).
        for level in 1..s.depth() {
            let side = 1u32 << level;
            for iv in 0..side {
                for iu in 0..side {
                    let c = s.node_box(level, iu, iv);
                    let p = s.node_box(level - 1, iu / 2, iv / 2);
                    for axis in 0..3 {
                        assert!(c.min[axis] >= p.min[axis] - 1e-6);
                        assert!(c.max[axis] <= p.max[axis] + 1e-6);
                    }
                }
            }
        }
    }

    #[test]
    fn frame_entry_points_match_the_trait() {
        let s = SubdivisionIntersector::new(&sphere_octant(), 1e-9);
        let ray = Ray::new(DVec3::new(0.3, 0.6, 5.0), -DVec3::Z).with_interval(0.5, 10.0);
        let frame = RayFrame::new(&ray).unwrap();
        let mut work = Work::default();
        assert_eq!(
            s.intersect(&ray, &mut work),
            s.intersect_in_frame(&frame, &mut work)
        );
        assert!(s.intersect_p_in_frame(&frame, &mut work));
        let short = frame.with_t_max(1.0);
        assert!(s.intersect_in_frame(&short, &mut work).is_none());
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(128))]

        /// On random bicubic patches, a ray aimed at a random surface point along the
        /// normal there (so not grazing at that point) hits at or before it, with a hit
        /// record that is on the patch and free of NaN, and `intersect_p` agrees.
        #[test]
        fn hits_aimed_rays_on_random_patches(
            coords in proptest::collection::vec(-1.0f64..1.0, 48),
            u in 0.0f64..1.0,
            v in 0.0f64..1.0,
            distance in 0.1f64..10.0,
            flip in proptest::bool::ANY,
        ) {
            let patch = BezierPatch::from_fn(3, 3, |i, j| {
                let k = 3 * (4 * i + j);
                DVec3::new(coords[k], coords[k + 1], coords[k + 2])
            });
            let d = patch.eval_derivatives(u, v);
            let cross = d.du.cross(d.dv);
            // Well-defined normals only (random nets can fold to a point).
            proptest::prop_assume!(cross.length() > 1e-3);
            let normal = if flip { -cross.normalize() } else { cross.normalize() };
            let ray = Ray::new(d.point + distance * normal, -normal);
            let s = SubdivisionIntersector::new(&patch, DEFAULT_TOLERANCE);
            let mut work = Work::default();
            let hit = s.intersect(&ray, &mut work);
            proptest::prop_assert!(hit.is_some(), "missed {:?}", ray);
            let hit = hit.unwrap();
            proptest::prop_assert!(hit.t <= distance * (1.0 + 1e-9) + 1e-9);
            proptest::prop_assert!(hit.normal.is_finite() && hit.point.is_finite());
            let on_patch = patch.eval(hit.u, hit.v);
            proptest::prop_assert!((on_patch - hit.point).length() < 1e-6);
            proptest::prop_assert!(s.intersect_p(&ray, &mut work));
        }
    }

    /// The closest root over the sub-patches of `level`, each traversed on its own, as an
    /// outer BVH would.
    fn closest_over_sub_patches(
        s: &SubdivisionIntersector,
        frame: &RayFrame,
        level: u32,
        work: &mut Work,
    ) -> Option<newton::NewtonRoot> {
        let mut best: Option<newton::NewtonRoot> = None;
        for k in 0..s.sub_patch_count(level) {
            let f = frame.with_t_max(best.map_or(frame.t_max, |b| b.t));
            if let Some(root) = s.intersect_sub_patch(&f, level, k, false, work) {
                best = Some(root);
            }
        }
        best
    }

    /// [`closest_over_sub_patches`] through `intersect_sub_patch_after`: with the closest
    /// root so far as its known root where `skip_known`, and with `leaving`.
    fn closest_skipping(
        s: &SubdivisionIntersector,
        frame: &RayFrame,
        level: u32,
        skip_known: bool,
        leaving: Option<&LeavingPoint>,
        work: &mut Work,
    ) -> Option<newton::NewtonRoot> {
        let mut best: Option<newton::NewtonRoot> = None;
        for k in 0..s.sub_patch_count(level) {
            let f = frame.with_t_max(best.map_or(frame.t_max, |b| b.t));
            let known = best.as_ref().filter(|_| skip_known);
            if let Some(root) =
                s.intersect_sub_patch_after(&f, level, k, known, leaving, false, work)
            {
                best = Some(root);
            }
        }
        best
    }

    /// Every level of sub-patches is a valid cut of the tree (the renderer picks one by scene
    /// size): on the teapot's patches, random rays find the same root over the sub-patches of
    /// each level as through the whole quadtree, to the tolerance, and inside the closed
    /// blob no ray misses at any level.
    #[test]
    fn sub_patches_at_every_level_agree_with_the_quadtree() {
        let teapot = crate::test_util::load_asset("teapot");
        let bounds = crate::test_util::model_bounds(&teapot);
        let rays = crate::test_util::random_rays(&bounds, 400, 7);
        let mut work = Work::default();
        let mut hits = 0;
        for patch in &teapot {
            let s = SubdivisionIntersector::new(patch, DEFAULT_TOLERANCE);
            for ray in &rays {
                let frame = RayFrame::new(ray).unwrap();
                let whole = s.traverse_from(&frame, (0, 0, 0), false, &mut work);
                for level in 0..=s.depth() + 1 {
                    let cut = closest_over_sub_patches(&s, &frame, level, &mut work);
                    match (whole, cut) {
                        (None, None) => {}
                        (Some(a), Some(b)) => {
                            assert!((a.t - b.t).abs() <= 1e-9 * (1.0 + a.t), "level {level}");
                            hits += 1;
                        }
                        _ => panic!("level {level}: {whole:?} vs {cut:?} for {ray:?}"),
                    }
                    let any = (0..s.sub_patch_count(level)).any(|k| {
                        s.intersect_sub_patch(&frame, level, k, true, &mut work)
                            .is_some()
                    });
                    assert_eq!(any, whole.is_some(), "level {level}");
                }
            }
        }
        assert!(hits > 1000, "only {hits} hits: the rays miss the teapot");

        let blob = crate::test_util::blob();
        let inside: Vec<_> = blob
            .iter()
            .map(|p| SubdivisionIntersector::new(p, DEFAULT_TOLERANCE))
            .collect();
        let mut rng = crate::test_util::Rng::new(11);
        for _ in 0..500 {
            let ray = Ray::new(DVec3::ZERO, rng.unit_vector());
            let frame = RayFrame::new(&ray).unwrap();
            for level in 0..=MAX_DEPTH {
                let hit = inside
                    .iter()
                    .any(|s| closest_over_sub_patches(s, &frame, level, &mut work).is_some());
                assert!(hit, "level {level}: {ray:?} escapes the blob");
            }
        }
    }

    /// The shortcut of `leaf_start`: a trace inside a corner triangle is never separated
    /// from the corners by an edge test, at any margin; and the shortcut does fire.
    #[test]
    fn traces_in_corner_triangles_are_never_separated() {
        let mut rng = crate::test_util::Rng::new(3);
        let mut inside = 0;
        for _ in 0..20_000 {
            let mut coordinate = || 4.0 * rng.next_f64() - 2.0;
            let x = [coordinate(), coordinate(), coordinate(), coordinate()];
            let y = [coordinate(), coordinate(), coordinate(), coordinate()];
            if !trace_in_corner_triangles(&x, &y) {
                continue;
            }
            inside += 1;
            for r2 in [0.0, 1e-12, 1e-3] {
                for (a, b) in [(0, 1), (1, 3), (3, 2), (2, 0), (0, 3), (1, 2)] {
                    assert!(!separated_by_edge(&x, &y, a, b, r2), "{x:?} {y:?} {a} {b}");
                }
                assert!(!beyond(x, 1.0, r2) && !beyond(y, 1.0, r2));
            }
        }
        assert!(inside > 2000, "only {inside} traces inside");
    }

    /// Leaves skipped after a known root (`intersect_sub_patch_after`) change no closest
    /// root on the teapot, and save Newton evaluations (rays through roots near leaf edges
    /// reach the neighbouring leaves).
    #[test]
    fn known_roots_skip_leaves_without_changing_the_closest_root() {
        let teapot = crate::test_util::load_asset("teapot");
        let bounds = crate::test_util::model_bounds(&teapot);
        let rays = crate::test_util::random_rays(&bounds, 1000, 13);
        let (mut plain, mut skipping) = (Work::default(), Work::default());
        let mut hits = 0;
        for patch in &teapot {
            let s = SubdivisionIntersector::new(patch, DEFAULT_TOLERANCE);
            let level = s.depth();
            for ray in &rays {
                let frame = RayFrame::new(ray).unwrap();
                let expected = closest_over_sub_patches(&s, &frame, level, &mut plain);
                let best = closest_skipping(&s, &frame, level, true, None, &mut skipping);
                match (expected, best) {
                    (None, None) => {}
                    (Some(a), Some(b)) => {
                        assert!((a.t - b.t).abs() <= 1e-9 * (1.0 + a.t), "{a:?} vs {b:?}");
                        hits += 1;
                    }
                    _ => panic!("{expected:?} vs {best:?} for {ray:?}"),
                }
            }
        }
        assert!(hits > 800, "only {hits} hits");
        // Measured: 5 212 against 6 017 evaluations of S; at least 5 % fewer.
        assert!(
            20 * skipping.newton_iterations < 19 * plain.newton_iterations,
            "{} vs {}",
            skipping.newton_iterations,
            plain.newton_iterations
        );
    }

    /// Rays leaving the teapot's patches from their hits (origin offset by twice the hit's
    /// error bound along the normal, to the side they go, in random directions) find, with
    /// the point they leave given as `leaving`, the same closest root over the patch's
    /// sub-patches as without it (on concave parts they hit the patch again), and take far
    /// fewer evaluations of S: Newton no longer rediscovers the origin.
    #[test]
    fn leaving_points_skip_leaves_without_changing_the_closest_root() {
        let teapot = crate::test_util::load_asset("teapot");
        let bounds = crate::test_util::model_bounds(&teapot);
        let rays = crate::test_util::random_rays(&bounds, 1500, 17);
        let mut rng = crate::test_util::Rng::new(29);
        let (mut plain, mut skipping) = (Work::default(), Work::default());
        let (mut leaving_rays, mut rehits) = (0, 0);
        for patch in &teapot {
            let s = SubdivisionIntersector::new(patch, DEFAULT_TOLERANCE);
            let level = s.depth();
            for ray in &rays {
                let frame = RayFrame::new(ray).unwrap();
                let Some(root) = closest_over_sub_patches(&s, &frame, level, &mut Work::default())
                else {
                    continue;
                };
                let hit = s.hit_from_root(&root);
                let side = if hit.normal.dot(ray.dir) < 0.0 {
                    hit.normal
                } else {
                    -hit.normal
                };
                let w = (side + 0.9 * rng.unit_vector()).normalize();
                if w.dot(side) < 0.05 {
                    continue;
                }
                let origin = hit.point + 2.0 * hit.error.dot(side.abs()) * side;
                let out = RayFrame::new(&Ray::new(origin, w)).unwrap();
                let point = LeavingPoint {
                    u: hit.u,
                    v: hit.v,
                    cos_incidence: hit.normal.dot(w),
                };
                let expected = closest_over_sub_patches(&s, &out, level, &mut plain);
                let best = closest_skipping(&s, &out, level, false, Some(&point), &mut skipping);
                match (expected, best) {
                    (None, None) => {}
                    (Some(a), Some(b)) => {
                        assert!((a.t - b.t).abs() <= 1e-9 * (1.0 + a.t), "{a:?} vs {b:?}");
                        rehits += 1;
                    }
                    _ => panic!("{expected:?} vs {best:?} leaving {point:?}"),
                }
                leaving_rays += 1;
            }
        }
        assert!(
            leaving_rays > 1500 && rehits > 30,
            "{leaving_rays} rays, {rehits} hits"
        );
        // Measured: 1 931 rays, 57 hitting the patch again; 984 against 7 920 evaluations of
        // S. At most half as many.
        assert!(
            2 * skipping.newton_iterations < plain.newton_iterations,
            "{} vs {}",
            skipping.newton_iterations,
            plain.newton_iterations
        );
    }

    /// Rays leaving the teapot's patches at grazing angles find where they meet the same
    /// patch again, on its concave parts, as the oracle on a fine split does
    /// ([`crate::test_util::assert_grazing_rays_meet_the_teapot_again`]): there the first
    /// Newton from the leaf's start converges back to the point the ray leaves, behind its
    /// origin, and the second crossing lies across a fold from it. (Before the twin search
    /// for this case, the restarts from the leaf's quarter points missed re-hits, the first
    /// at t = 0.011.)
    #[test]
    fn grazing_rays_leaving_a_patch_find_where_they_meet_it_again() {
        let intersectors: Vec<SubdivisionIntersector> = crate::test_util::load_asset("teapot")
            .iter()
            .map(|p| SubdivisionIntersector::new(p, DEFAULT_TOLERANCE))
            .collect();
        crate::test_util::assert_grazing_rays_meet_the_teapot_again(
            |patch, ray| {
                let s = &intersectors[patch];
                let frame = RayFrame::new(ray)?;
                let root = closest_over_sub_patches(s, &frame, s.depth(), &mut Work::default())?;
                Some(s.hit_from_root(&root))
            },
            |patch, ray, leaving| {
                let s = &intersectors[patch];
                let frame = RayFrame::new(ray)?;
                let work = &mut Work::default();
                let root = closest_skipping(s, &frame, s.depth(), true, Some(leaving), work);
                root.map(|r| r.t)
            },
        );
    }

    /// A flat bilinear patch (the renderer's ground) has exact normal cones: rays grazing
    /// it at 0.5° hit where the plane says, without a twin search (which costs ~25
    /// evaluations of S where the sampled cones of curved patches call for it).
    #[test]
    fn grazing_rays_on_a_flat_bilinear_patch_need_no_twin_search() {
        let ground = BezierPatch::from_fn(1, 1, |i, j| {
            DVec3::new(20.0 * j as f64 - 10.0, 20.0 * i as f64 - 10.0, 0.0)
        });
        let s = SubdivisionIntersector::new(&ground, DEFAULT_TOLERANCE);
        let angle = 0.5f64.to_radians();
        for k in 0..50 {
            let x = -9.0 + 0.2 * k as f64;
            let dir = DVec3::new(angle.cos(), 0.0, -angle.sin());
            let ray = Ray::new(DVec3::new(x, 1.0, 0.05), dir);
            let mut work = Work::default();
            let hit = s
                .intersect(&ray, &mut work)
                .expect("grazing ray hits the ground");
            let expected = 0.05 / angle.sin();
            assert!((hit.t - expected).abs() <= 1e-9 * expected, "{hit:?}");
            assert!(hit.point.z.abs() < 1e-12);
            assert!(work.newton_iterations <= 6, "{work:?}");
        }
    }

    /// Rays skimming the bottom of the bowl z = x² + y² (a degree-2 patch over [−1, 1]²)
    /// meet it twice close together, across the fold where the ray touches the surface's
    /// silhouette; whichever root Newton lands on first, the reported hit is the nearer one
    /// (the twin search, and its rule of skipping twins the model puts behind the root).
    #[test]
    fn skimming_rays_report_the_nearer_of_two_close_roots() {
        let (x, square) = ([-1.0, 0.0, 1.0], [1.0, -1.0, 1.0]);
        let bowl = BezierPatch::from_fn(2, 2, |i, j| DVec3::new(x[j], x[i], square[j] + square[i]));
        let s = SubdivisionIntersector::new(&bowl, DEFAULT_TOLERANCE);
        let mut rng = crate::test_util::Rng::new(17);
        let mut work = Work::default();
        let mut checked = 0;
        for _ in 0..2000 {
            // Heights 1e-6..1e-2 above the bottom, nearly horizontal in any direction.
            let height = 10f64.powf(-6.0 + 4.0 * rng.next_f64());
            let angle = std::f64::consts::TAU * rng.next_f64();
            let dir = DVec3::new(angle.cos(), angle.sin(), 0.02 * (rng.next_f64() - 0.5));
            let offset = 0.5 * height.sqrt() * (rng.next_f64() - 0.5);
            let side = DVec3::new(-angle.sin(), angle.cos(), 0.0);
            let origin = DVec3::new(0.0, 0.0, height) - 2.0 * dir + offset * side;
            // (oₓ + t·dₓ)² + (o_y + t·d_y)² − (o_z + t·d_z) = 0.
            let a = dir.x * dir.x + dir.y * dir.y;
            let b = 2.0 * (origin.x * dir.x + origin.y * dir.y) - dir.z;
            let c = origin.x * origin.x + origin.y * origin.y - origin.z;
            let disc = b * b - 4.0 * a * c;
            let ray = Ray::new(origin, dir);
            let hit = s.intersect(&ray, &mut work);
            if disc < 1e-12 * b * b {
                continue; // Tangent or missing, to rounding: either answer is right.
            }
            let (near, far) = (
                (-b - disc.sqrt()) / (2.0 * a),
                (-b + disc.sqrt()) / (2.0 * a),
            );
            let hit = hit.unwrap_or_else(|| panic!("missed {ray:?}"));
            // The depth of a grazing hit is only as exact as the residual over the sine of
            // the grazing angle; the roots are well apart compared with that.
            assert!(
                (hit.t - near).abs() < 0.01 * (far - near),
                "{} vs {near} (far {far}) for {ray:?}",
                hit.t
            );
            checked += 1;
        }
        assert!(checked > 1500, "only {checked} rays with two roots");
    }

    /// `leaf_misses` never claims a miss for a ray through a point of the leaf (rays aimed
    /// at random points of random teapot leaves from random directions, grazing ones
    /// included, and from origins near the surface), and it does prove misses: for random
    /// rays it rules out most leaves that the ray-frame test of `leaf_start` lets through
    /// but where Newton finds no root.
    #[test]
    fn miss_proofs_hold_for_rays_through_the_leaf() {
        let teapot = crate::test_util::load_asset("teapot");
        let mut rng = crate::test_util::Rng::new(23);
        for patch in &teapot {
            let s = SubdivisionIntersector::new(patch, DEFAULT_TOLERANCE);
            let side = 1u32 << s.depth();
            for _ in 0..300 {
                let (iu, iv) = (
                    (rng.next_f64() * side as f64) as u32,
                    (rng.next_f64() * side as f64) as u32,
                );
                let (iu, iv) = (iu.min(side - 1), iv.min(side - 1));
                let h = 1.0 / side as f64;
                let (u, v) = (
                    (iu as f64 + rng.next_f64()) * h,
                    (iv as f64 + rng.next_f64()) * h,
                );
                let target = patch.eval(u, v);
                let distance = 10f64.powf(-3.0 + 4.0 * rng.next_f64());
                let origin = target + distance * rng.unit_vector();
                let frame = RayFrame::new(&Ray::new(origin, target - origin)).unwrap();
                assert!(
                    !s.leaf_misses(&frame, iu, iv),
                    "leaf ({iu}, {iv}) at ({u}, {v}) from {origin}"
                );
            }
        }
        let bounds = crate::test_util::model_bounds(&teapot);
        let rays = crate::test_util::random_rays(&bounds, 3000, 29);
        let mut work = Work::default();
        let (mut rootless, mut proved) = (0, 0);
        for patch in &teapot {
            let s = SubdivisionIntersector::new(patch, DEFAULT_TOLERANCE);
            let side = 1u32 << s.depth();
            for ray in &rays {
                let frame = RayFrame::new(ray).unwrap();
                for k in 0..side * side {
                    let (iu, iv) = (k % side, k / side);
                    let Some((_, a, b)) = s.leaf_start(&frame, iu, iv) else {
                        continue;
                    };
                    if s.leaf_root(&frame, iu, iv, (a, b), true, &mut work)
                        .is_some()
                    {
                        continue;
                    }
                    rootless += 1;
                    proved += s.leaf_misses(&frame, iu, iv) as u32;
                }
            }
        }
        // Measured: 133 of 173.
        assert!(
            rootless > 100 && 2 * proved > rootless,
            "{proved} of {rootless}"
        );
    }

    #[test]
    fn f32_rounding_is_outward() {
        for x in [0.1, -0.1, 1.0 / 3.0, -2.7e-9, 0.0, 1e30, -1e-40, 3.15] {
            assert!((f32_down(x) as f64) <= x && (f32_up(x) as f64) >= x, "{x}");
            assert!(
                ((f32_up(x) - f32_down(x)) as f64).abs()
                    <= 2.0 * f32::EPSILON as f64 * x.abs() + 1e-44
            );
        }
    }

    #[test]
    fn hits_a_dome_from_above() {
        let patch = sphere_octant();
        let s = SubdivisionIntersector::new(&patch, 1e-9);
        let mut work = Work::default();
        let ray = Ray::new(DVec3::new(0.3, 0.6, 5.0), -DVec3::Z);
        let hit = s.intersect(&ray, &mut work).unwrap();
        let expected = patch.eval(hit.u, hit.v);
        assert!((hit.point - expected).length() < 1e-12);
        assert!((hit.point.x - 0.3).abs() < 1e-8 && (hit.point.y - 0.6).abs() < 1e-8);
        assert!((hit.t - (5.0 - hit.point.z)).abs() < 1e-8);
        assert!(s.intersect_p(&ray, &mut work));
        let miss = Ray::new(DVec3::new(1.3, 0.6, 5.0), -DVec3::Z);
        assert!(s.intersect(&miss, &mut work).is_none());
        assert!(!s.intersect_p(&miss, &mut work));
    }
}
