//! Statistics in the spirit of pbrt's `--stats`: counters gathered per tile and summed (so
//! they do not depend on the thread count), printed as one grouped block.

use std::fmt;
use std::ops::AddAssign;
use std::time::Duration;

use patchtrace_patch::Work;

use crate::phases::PhaseTimes;

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// From the camera (including the pixel-centre rays traced for AOVs).
    pub camera: u64,
    /// Of `camera`, those resolved as misses without a BVH query: their tile sees none of
    /// the geometry's top boxes (see `render::render_tile`).
    pub camera_culled: u64,
    /// Towards lights (any-hit).
    pub shadow: u64,
    /// Mirror, glass and glossy reflections and refractions.
    pub specular: u64,
    /// Diffuse bounces.
    pub diffuse: u64,
    /// Ambient-occlusion probes (any-hit).
    pub ambient_occlusion: u64,
}

impl RayCounts {
    /// All rays traced: the sum of every kind (`camera_culled` is part of `camera`).
    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.specular + self.diffuse + self.ambient_occlusion
    }
}

impl AddAssign for RayCounts {
    fn add_assign(&mut self, o: Self) {
        self.camera += o.camera;
        self.camera_culled += o.camera_culled;
        self.shadow += o.shadow;
        self.specular += o.specular;
        self.diffuse += o.diffuse;
        self.ambient_occlusion += o.ambient_occlusion;
    }
}

/// What a render did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderCounters {
    /// Rays traced, by kind.
    pub rays: RayCounts,
    /// Intersection work done for them.
    pub work: Work,
}

impl AddAssign for RenderCounters {
    fn add_assign(&mut self, o: Self) {
        self.rays += o.rays;
        self.work += o.work;
    }
}

/// The full statistics block.
#[derive(Clone, Debug, Default)]
pub struct Stats {
    /// Name of the intersection method.
    pub method: String,
    /// Name of the integrator.
    pub integrator: String,
    /// Worker threads of the render.
    pub threads: usize,
    /// Width of the rendered window, in pixels.
    pub width: u32,
    /// Height of the rendered window, in pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Patches in the scene, over all objects.
    pub patches: usize,
    /// Primitives the BVH was built over.
    pub primitives: usize,
    /// Wall time to load the scene and its models.
    pub load: Duration,
    /// Wall time to prepare the intersectors and build the BVH.
    pub build: Duration,
    /// Wall time of the render itself.
    pub render: Duration,
    /// Wall time to write the image.
    pub write: Duration,
    /// Rays and intersection work, summed over tiles.
    pub counters: RenderCounters,
    /// Where the render's time went, if it was timed ([`crate::render::render_timed`]).
    pub phases: Option<PhaseTimes>,
    /// Bytes of prepared geometry ([`crate::Accel::geometry_bytes`]).
    pub geometry_bytes: usize,
    /// Bytes of the acceleration structure ([`crate::Accel::bvh_bytes`]).
    pub bvh_bytes: usize,
    /// Geometry and acceleration structure together as predicted before the build
    /// ([`crate::Accel::estimate`]), if it was.
    pub estimated_bytes: Option<usize>,
}

impl Stats {
    /// Millions of rays per second of the render phase.
    pub fn mrays_per_second(&self) -> f64 {
        let s = self.render.as_secs_f64();
        if s > 0.0 {
            self.counters.rays.total() as f64 / s / 1e6
        } else {
            0.0
        }
    }
}

fn bytes(b: usize) -> String {
    if b >= 1 << 20 {
        format!("{:.2} MiB", b as f64 / (1u64 << 20) as f64)
    } else if b >= 1 << 10 {
        format!("{:.1} KiB", b as f64 / 1024.0)
    } else {
        format!("{b} B")
    }
}

impl fmt::Display for Stats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let row = |f: &mut fmt::Formatter<'_>, name: &str, value: String| {
            writeln!(f, "    {name:<34}{value:>16}")
        };
        writeln!(f, "Statistics")?;
        writeln!(f, "  Setup")?;
        row(f, "Method", self.method.clone())?;
        row(f, "Integrator", self.integrator.clone())?;
        row(
            f,
            "Image",
            format!("{}x{}, {} spp", self.width, self.height, self.spp),
        )?;
        row(f, "Threads", self.threads.to_string())?;
        row(f, "Patches", self.patches.to_string())?;
        row(f, "BVH primitives", self.primitives.to_string())?;
        writeln!(f, "  Time")?;
        for (name, d) in [
            ("Load (scene, models)", self.load),
            ("Build (intersectors, BVH)", self.build),
            ("Render", self.render),
            ("Write", self.write),
        ] {
            row(f, name, format!("{:.3} s", d.as_secs_f64()))?;
        }
        if let Some(phases) = &self.phases {
            write!(f, "{phases}")?;
            // Tiles' time against the threads' time: the rest is waiting (the tail of the
            // render, when fewer tiles than threads are left) and scheduling.
            let threads = self.render.as_secs_f64() * self.threads as f64;
            writeln!(f, "    {:<34}{threads:>10.3}", "render wall time x threads")?;
        }
        let r = &self.counters.rays;
        writeln!(f, "  Rays")?;
        row(f, "Camera", r.camera.to_string())?;
        row(f, "  of which culled by tile", r.camera_culled.to_string())?;
        row(f, "Shadow", r.shadow.to_string())?;
        row(f, "Specular (reflect, refract)", r.specular.to_string())?;
        row(f, "Diffuse bounces", r.diffuse.to_string())?;
        row(f, "Ambient occlusion", r.ambient_occlusion.to_string())?;
        row(f, "Total", r.total().to_string())?;
        row(
            f,
            "Render throughput",
            format!("{:.3} Mrays/s", self.mrays_per_second()),
        )?;
        let w = &self.counters.work;
        let per_ray = |x: u64| {
            if r.total() > 0 {
                format!("{x} ({:.2}/ray)", x as f64 / r.total() as f64)
            } else {
                x.to_string()
            }
        };
        writeln!(f, "  Intersection work ({})", self.method)?;
        row(f, "Nodes visited", per_ray(w.nodes_visited))?;
        row(f, "Patches split", per_ray(w.patches_split))?;
        row(f, "Clipping iterations", per_ray(w.clip_iterations))?;
        row(f, "Newton iterations", per_ray(w.newton_iterations))?;
        row(f, "Triangles tested", per_ray(w.triangles_tested))?;
        row(f, "Work caps reached", w.cap_hits.to_string())?;
        writeln!(f, "  Memory")?;
        row(f, "Geometry", bytes(self.geometry_bytes))?;
        row(f, "Acceleration structure", bytes(self.bvh_bytes))?;
        row(f, "Total", bytes(self.geometry_bytes + self.bvh_bytes))?;
        if let Some(estimated) = self.estimated_bytes {
            row(f, "Total as estimated before the build", bytes(estimated))?;
        }
        Ok(())
    }
}
