//! Integrators: what a camera ray's colour is.
//!
//! - `shaded`: a path tracer with next-event estimation (light sampling with shadow rays at
//!   every non-delta vertex), the sky reached by escaping rays, mirror and glass followed to
//!   the depth limit, Russian roulette after three bounces.
//! - `ao`: ambient occlusion, one cosine-distributed probe per sample.
//! - `depth`, `normals`, `uv`, `id`, `cost`: debug views of the first hit.
//!
//! Secondary rays start at pbrt-v4's error-bounded offset from the hit ([`spawn_ray`]).

use glam::DVec3;
use patchtrace_patch::{Ray, Work};

use crate::accel::{Accel, SurfaceHit};
use crate::material::{Color, Material};
use crate::phases::{Clock, NoClock, Phase};
use crate::sampler::{Sampler, cosine_hemisphere, to_world};
use crate::scene::Scene;
use crate::stats::RenderCounters;

/// The integrators of `--integrator`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum IntegratorKind {
    #[default]
    /// The path tracer with next-event estimation.
    Shaded,
    /// Ambient occlusion: one cosine-distributed probe per sample.
    Ao,
    /// Distance to the first hit.
    Depth,
    /// The shading normal at the first hit, as colour.
    Normals,
    /// The (u, v) of the first hit, as colour.
    Uv,
    /// A colour per object and patch.
    Id,
    /// Intersection work per pixel, as a heat map.
    Cost,
}

impl IntegratorKind {
    /// Every integrator, in the order `--help` lists them.
    pub const ALL: [IntegratorKind; 7] = [
        IntegratorKind::Shaded,
        IntegratorKind::Ao,
        IntegratorKind::Depth,
        IntegratorKind::Normals,
        IntegratorKind::Uv,
        IntegratorKind::Id,
        IntegratorKind::Cost,
    ];

    /// Whether [`Context::sample`] gives every ray that meets nothing the same colour (for
    /// the same work), drawing no random numbers and tracing no further rays: all but the
    /// path tracer, whose escaping rays see the sky and the lights in their direction.
    pub fn misses_are_uniform(self) -> bool {
        self != IntegratorKind::Shaded
    }

    /// The integrator's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Shaded => "shaded",
            IntegratorKind::Ao => "ao",
            IntegratorKind::Depth => "depth",
            IntegratorKind::Normals => "normals",
            IntegratorKind::Uv => "uv",
            IntegratorKind::Id => "id",
            IntegratorKind::Cost => "cost",
        }
    }
}

impl std::str::FromStr for IntegratorKind {
    type Err = String;

    /// The integrator named by [`IntegratorKind::name`] (exactly, lower case); the error
    /// lists every name.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        IntegratorKind::ALL
            .into_iter()
            .find(|i| i.name() == text)
            .ok_or_else(|| {
                let names: Vec<&str> = IntegratorKind::ALL.map(IntegratorKind::name).to_vec();
                format!(
                    "unknown integrator `{text}` (expected one of: {})",
                    names.join(", ")
                )
            })
    }
}

/// pbrt-v4 `OffsetRayOrigin`: moves `p` along the normal `n` by the projection of its error
/// box onto n, d = |n|·error, to the side of `w`, then one ulp further away in each offset
/// component. The true surface lies inside p ± error, so the offset point is strictly on
/// `w`'s side of it and the new ray cannot re-hit the surface it leaves at t ≈ 0.
pub fn offset_ray_origin(p: DVec3, error: DVec3, n: DVec3, w: DVec3) -> DVec3 {
    let d = n.abs().dot(error);
    let mut offset = d * n;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = po[i].next_up();
        } else if offset[i] < 0.0 {
            po[i] = po[i].next_down();
        }
    }
    po
}

/// A ray leaving `hit` in the unit direction `w`, up to `t_max`.
pub fn spawn_ray(hit: &SurfaceHit, w: DVec3, t_max: f64) -> Ray {
    let origin = offset_ray_origin(hit.point, hit.error, hit.normal, w);
    Ray::new(origin, w).with_interval(0.0, t_max)
}

/// What the integrator needs besides the ray.
#[derive(Debug)]
pub struct Context<'a> {
    /// The scene being rendered (lights, materials, sky).
    pub scene: &'a Scene,
    /// The scene's geometry, prepared for one method.
    pub accel: &'a Accel,
    /// What to compute.
    pub kind: IntegratorKind,
    /// Reach of ambient-occlusion probes.
    pub ao_distance: f64,
    /// Depth-view range: distances mapped to white (near) … black (far).
    pub depth_range: (f64, f64),
}

impl<'a> Context<'a> {
    /// The context [`render`](crate::render::render) uses for `scene`: AO probes reach the
    /// scene's bounding radius, and the depth view spans the scene's bounding sphere seen
    /// from the eye.
    pub fn for_scene(scene: &'a Scene, accel: &'a Accel, kind: IntegratorKind) -> Self {
        let radius = 0.5 * scene.bounds.diagonal();
        let distance = (scene.bounds.center() - scene.camera.eye).length();
        Context {
            scene,
            accel,
            kind,
            ao_distance: radius,
            depth_range: ((distance - radius).max(0.0), distance + radius),
        }
    }

    fn material(&self, hit: &SurfaceHit) -> &Material {
        &self.scene.materials[self.scene.objects[hit.object as usize].material]
    }

    /// The first hit of a ray spawned from `from` ([`spawn_ray`]).
    fn trace_from(
        &self,
        ray: &Ray,
        from: &SurfaceHit,
        counters: &mut RenderCounters,
    ) -> Option<SurfaceHit> {
        self.accel.intersect_from(ray, from, &mut counters.work)
    }

    /// Whether a ray spawned from `from` ([`spawn_ray`]) hits anything.
    fn occluded_from(&self, ray: &Ray, from: &SurfaceHit, counters: &mut RenderCounters) -> bool {
        self.accel.intersect_p_from(ray, from, &mut counters.work)
    }

    /// The colour of one camera sample whose ray `ray` first hit `first` (traced by the
    /// caller, so it can share the hit with the AOVs). Inlined into the render loop: the
    /// debug views are a few instructions, less than the call (the path tracer and
    /// ambient occlusion stay out of line).
    #[inline(always)]
    pub fn sample(
        &self,
        ray: &Ray,
        first: Option<&SurfaceHit>,
        first_work: &Work,
        sampler: &mut Sampler,
        counters: &mut RenderCounters,
    ) -> Color {
        self.sample_timed(ray, first, first_work, sampler, counters, &mut NoClock)
    }

    /// [`Context::sample`], telling `clock` when its secondary rays are traced (shading
    /// before each, [`Phase::Shadow`] or [`Phase::Bounce`] after).
    #[inline(always)]
    pub(crate) fn sample_timed<C: Clock>(
        &self,
        ray: &Ray,
        first: Option<&SurfaceHit>,
        first_work: &Work,
        sampler: &mut Sampler,
        counters: &mut RenderCounters,
        clock: &mut C,
    ) -> Color {
        match self.kind {
            IntegratorKind::Shaded => self.path(ray, first.copied(), sampler, counters, clock),
            IntegratorKind::Ao => match first {
                None => Color::ONE,
                Some(h) => self.ambient_occlusion(ray, h, sampler, counters, clock),
            },
            IntegratorKind::Depth => first.map_or(Color::ZERO, |h| {
                let (near, far) = self.depth_range;
                Color::splat(((far - h.t) / (far - near)).clamp(0.0, 1.0))
            }),
            IntegratorKind::Normals => {
                first.map_or(Color::ZERO, |h| 0.5 * (h.shading_normal + DVec3::ONE))
            }
            IntegratorKind::Uv => first.map_or(Color::ZERO, |h| Color::new(h.u, h.v, 0.0)),
            IntegratorKind::Id => first.map_or(Color::ZERO, |h| id_color(h.object, h.patch)),
            // Replaced by a normalised heat map of the cost AOV after rendering.
            IntegratorKind::Cost => Color::splat(first_work.total() as f64),
        }
    }

    /// One ambient-occlusion probe from the hit `h` of `ray`: white if it escapes.
    #[inline(never)]
    fn ambient_occlusion<C: Clock>(
        &self,
        ray: &Ray,
        h: &SurfaceHit,
        sampler: &mut Sampler,
        counters: &mut RenderCounters,
        clock: &mut C,
    ) -> Color {
        let n = facing(h.normal, ray.dir);
        let ns = facing(h.shading_normal, ray.dir);
        let w = to_world(cosine_hemisphere(sampler.next_2d()), ns);
        if w.dot(n) <= 0.0 {
            return Color::ZERO;
        }
        counters.rays.ambient_occlusion += 1;
        let probe = spawn_ray(h, w, self.ao_distance);
        clock.lap(Phase::Shading);
        let occluded = self.occluded_from(&probe, h, counters);
        clock.lap(Phase::Shadow);
        if occluded { Color::ZERO } else { Color::ONE }
    }

    /// The path tracer.
    #[inline(never)]
    fn path<C: Clock>(
        &self,
        camera_ray: &Ray,
        first: Option<SurfaceHit>,
        sampler: &mut Sampler,
        counters: &mut RenderCounters,
        clock: &mut C,
    ) -> Color {
        let mut path = PathState {
            radiance: Color::ZERO,
            throughput: Color::ONE,
            ray: *camera_ray,
            depth: 0,
            emitter: None,
            after_diffuse: false,
        };
        let mut hit = first;
        loop {
            self.add_lights_in_view(&mut path, hit.map_or(f64::INFINITY, |h| h.t));
            let Some(h) = hit else {
                path.radiance += path.throughput * self.scene.sky.radiance(path.ray.dir);
                break;
            };
            if path.depth >= self.scene.max_depth {
                break;
            }
            if !self.scatter(&mut path, &h, sampler, counters, clock) {
                break;
            }
            clock.lap(Phase::Shading);
            hit = self.trace_from(&path.ray, &h, counters);
            clock.lap(Phase::Bounce);
        }
        path.radiance
    }

    /// Adds the emission of the area lights that `path.ray` meets before `t_geometry`,
    /// weighted against the light sampling of the vertex it left from.
    fn add_lights_in_view(&self, path: &mut PathState, t_geometry: f64) {
        let ray = &path.ray;
        for light in &self.scene.lights {
            if let Some((t, le)) = light.intersect(ray.origin, ray.dir)
                && t < t_geometry
            {
                let weight = match &path.emitter {
                    Some(bounce) => match bounce.bsdf_pdf() {
                        bsdf_pdf if bsdf_pdf > 0.0 => {
                            power_heuristic(bsdf_pdf, light.pdf(bounce.point, ray.dir))
                        }
                        _ => 1.0,
                    },
                    None => 1.0,
                };
                path.radiance += path.throughput * le * weight;
            }
        }
    }

    /// Shades the hit `h` of `path.ray`: light sampling, then a BSDF-sampled bounce that
    /// becomes the path's next ray. False when the path ends here.
    fn scatter<C: Clock>(
        &self,
        path: &mut PathState,
        h: &SurfaceHit,
        sampler: &mut Sampler,
        counters: &mut RenderCounters,
        clock: &mut C,
    ) -> bool {
        let material = if path.after_diffuse {
            &self.material(h).regularized(REGULARIZED_ROUGHNESS)
        } else {
            self.material(h)
        };
        let wo = -path.ray.dir;
        let is_glass = matches!(material, Material::Glass { .. });
        // Non-glass materials are two-sided: shade on the side the ray arrives from.
        let ng = facing(h.normal, path.ray.dir);
        let ns = if is_glass {
            h.shading_normal
        } else {
            facing(h.shading_normal, path.ray.dir)
        };

        if material.has_smooth_lobe() {
            let shading = Shading {
                material,
                wo,
                ng,
                ns,
            };
            self.sample_lights(path, h, &shading, sampler, counters, clock);
        }

        let Some(bs) = material.sample(wo, ns, sampler.next_2d(), sampler.next_1d()) else {
            return false;
        };
        // A reflection must leave on the arriving side of the true surface, a
        // transmission on the other (shading normals can disagree at silhouettes).
        let leaves_front = bs.wi.dot(ng) > 0.0;
        if leaves_front == bs.transmitted {
            return false;
        }
        path.throughput *= bs.weight;
        if path.throughput == Color::ZERO {
            return false;
        }
        if bs.specular {
            counters.rays.specular += 1;
        } else {
            counters.rays.diffuse += 1;
        }
        path.after_diffuse |= !bs.specular;
        path.ray = spawn_ray(h, bs.wi, f64::INFINITY);
        path.depth += 1;
        // The BSDF-sampled direction may reach an area light before any geometry: its
        // share of the power heuristic (all of it after a delta lobe).
        path.emitter = Some(Bounce {
            point: h.point,
            density: if bs.specular {
                None
            } else {
                Some((material.clone(), wo, bs.wi, ns))
            },
        });
        survives_roulette(path, sampler)
    }

    /// Next-event estimation at `h`: one sample of each light, with a shadow ray.
    fn sample_lights<C: Clock>(
        &self,
        path: &mut PathState,
        h: &SurfaceHit,
        shading: &Shading,
        sampler: &mut Sampler,
        counters: &mut RenderCounters,
        clock: &mut C,
    ) {
        let Shading {
            material,
            wo,
            ng,
            ns,
        } = *shading;
        for light in &self.scene.lights {
            let Some(ls) = light.sample(h.point, sampler.next_2d()) else {
                continue;
            };
            if ls.wi.dot(ng) <= 0.0 {
                continue;
            }
            let (f, bsdf_pdf) = material.eval_and_pdf(wo, ls.wi, ns);
            if f == Color::ZERO {
                continue;
            }
            counters.rays.shadow += 1;
            let shadow = spawn_ray(h, ls.wi, ls.distance);
            clock.lap(Phase::Shading);
            let occluded = self.occluded_from(&shadow, h, counters);
            clock.lap(Phase::Shadow);
            if !occluded {
                // Power heuristic (Veach and Guibas, SIGGRAPH 1995) against BSDF
                // sampling, which can also reach area lights.
                let weight = if light.is_delta() {
                    1.0
                } else {
                    power_heuristic(light.pdf(h.point, ls.wi), bsdf_pdf)
                };
                path.radiance += path.throughput * f * ls.weight * weight;
            }
        }
    }
}

/// A path of the path tracer between its vertices.
struct PathState {
    radiance: Color,
    throughput: Color,
    /// The ray leaving the last vertex (the camera ray at first).
    ray: Ray,
    /// Bounces so far.
    depth: u32,
    /// After a bounce: where it left from and how to find the BSDF density of its
    /// direction (`None` for the camera ray, which light sampling cannot reproduce).
    emitter: Option<Bounce>,
    after_diffuse: bool,
}

/// The vertex a bounce ray left and what its direction's BSDF density is computed from: the
/// density weighs a light the ray reaches against light sampling, and few bounce rays
/// reach one, so it is computed only then (it costs a `powf` for the glossy lobes).
struct Bounce {
    point: DVec3,
    /// The material as sampled (regularised or not) with wo, wi and the shading normal;
    /// `None` after a delta lobe, whose density light sampling cannot reproduce.
    density: Option<(Material, DVec3, DVec3, DVec3)>,
}

impl Bounce {
    /// The BSDF density of the bounce's direction (0 after a delta lobe).
    fn bsdf_pdf(&self) -> f64 {
        self.density
            .as_ref()
            .map_or(0.0, |(material, wo, wi, ns)| material.pdf(*wo, *wi, *ns))
    }
}

/// How a hit is shaded: its material, the outgoing direction and the geometric and shading
/// normals as [`Context::scatter`] turned them.
#[derive(Clone, Copy)]
struct Shading<'a> {
    material: &'a Material,
    wo: DVec3,
    ng: DVec3,
    ns: DVec3,
}

/// Russian roulette after three bounces: the path survives with probability of the
/// throughput's largest component, capped at 0.95; dividing by it keeps the estimate
/// unbiased.
fn survives_roulette(path: &mut PathState, sampler: &mut Sampler) -> bool {
    if path.depth > 3 {
        let q = path.throughput.max_element().min(0.95);
        if sampler.next_1d() >= q {
            return false;
        }
        path.throughput /= q;
    }
    true
}

/// Roughness of glossy lobes met after a diffuse bounce (see [`Material::regularized`]):
/// 0.4 is a lobe of about ±20°, wide enough for light sampling to find a sphere light that
/// subtends a few degrees.
const REGULARIZED_ROUGHNESS: f64 = 0.4;

/// The power heuristic with β = 2: the weight of a strategy of density `a` against one of
/// density `b`.
fn power_heuristic(a: f64, b: f64) -> f64 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 { a2 / (a2 + b2) } else { 0.0 }
}

/// `n` turned to face against `dir` (towards where the ray came from).
fn facing(n: DVec3, dir: DVec3) -> DVec3 {
    if n.dot(dir) > 0.0 { -n } else { n }
}

/// A distinct, stable colour per (object, patch).
fn id_color(object: u32, patch: u32) -> Color {
    let mut s = Sampler::new(patch, object, 0, 0x1d);
    0.15 + 0.85 * Color::new(s.next_1d(), s.next_1d(), s.next_1d())
}

/// A black → red → yellow → white heat map of x ∈ [0, 1].
pub fn heat_color(x: f64) -> Color {
    let x = x.clamp(0.0, 1.0);
    Color::new(
        (3.0 * x).min(1.0),
        (3.0 * x - 1.0).clamp(0.0, 1.0),
        (3.0 * x - 2.0).clamp(0.0, 1.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_moves_past_the_error_box() {
        let p = DVec3::new(1.0, 2.0, 3.0);
        let err = DVec3::splat(1e-10);
        let n = DVec3::new(0.0, 0.6, 0.8);
        let up = offset_ray_origin(p, err, n, n);
        let down = offset_ray_origin(p, err, n, -n);
        // The error box's support along n is |n|·err = 1.4e-10.
        assert!((up - p).dot(n) >= 1.4e-10);
        assert!((down - p).dot(n) <= -1.4e-10);
    }

    /// Rays that meet nothing get one colour, draw no numbers and trace nothing for every
    /// integrator that says so (the render loop fills culled tiles from one pixel), and the
    /// path tracer's do depend on the direction (its sky has a gradient).
    #[test]
    fn misses_are_uniform_where_claimed() {
        use crate::accel::AccelOptions;
        let scene = Scene::embedded_default().unwrap();
        let accel = Accel::build(&scene.objects, &AccelOptions::default(), 10.0);
        let kinds = IntegratorKind::ALL;
        let eye = scene.camera.eye;
        let rays = [
            DVec3::Z,
            DVec3::new(0.3, -0.2, -0.9),
            DVec3::new(-0.7, 0.7, 0.1),
        ]
        .map(|d| Ray::new(eye, d.normalize()));
        for kind in kinds {
            let ctx = Context {
                scene: &scene,
                accel: &accel,
                kind,
                ao_distance: 1.0,
                depth_range: (1.0, 20.0),
            };
            let colors: Vec<Color> = rays
                .iter()
                .enumerate()
                .map(|(i, ray)| {
                    let mut counters = RenderCounters::default();
                    let mut sampler = Sampler::new(i as u32, 7, 3, 11);
                    let c = ctx.sample(ray, None, &Work::default(), &mut sampler, &mut counters);
                    if kind.misses_are_uniform() {
                        assert_eq!(counters, RenderCounters::default(), "{kind:?}");
                        let first = Sampler::new(i as u32, 7, 3, 11).next_1d();
                        assert_eq!(sampler.next_1d(), first, "{kind:?} drew numbers");
                    }
                    c
                })
                .collect();
            let uniform = colors.iter().all(|c| *c == colors[0]);
            assert_eq!(uniform, kind.misses_are_uniform(), "{kind:?}: {colors:?}");
        }
    }

    #[test]
    fn heat_map_ends() {
        assert_eq!(heat_color(0.0), Color::ZERO);
        assert_eq!(heat_color(1.0), Color::ONE);
    }
}
