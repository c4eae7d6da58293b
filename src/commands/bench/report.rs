//! The figures of `patchtrace bench`, as printed and serialised with `--json`.

use std::collections::HashMap;

use serde::Serialize;

/// Every figure of `patchtrace bench`.
#[derive(Debug, Serialize)]
pub struct Report {
    pub scene: String,
    pub machine: Machine,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub integrator: String,
    pub repeat: u32,
    pub tolerance: f64,
    pub tess_grid: u32,
    /// `--tess-tolerance`, if the tessellation was adaptive.
    pub tess_tolerance: Option<f64>,
    pub patches: usize,
    /// embree-ref on the same view, one entry per thread count and packet size (empty
    /// without --embree).
    pub embree: Vec<EmbreeRun>,
    /// One entry per method and thread count.
    pub runs: Vec<Run>,
}

/// Where the figures were measured.
#[derive(Debug, Serialize)]
pub struct Machine {
    pub cpu: Option<String>,
    pub logical_cores: usize,
    /// `/proc/loadavg` (1, 5, 15 minutes) when the bench started.
    pub load_average: Option<[f64; 3]>,
}

/// One method at one thread count.
#[derive(Debug, Serialize)]
pub struct Run {
    pub method: String,
    pub threads: u32,
    pub build_seconds: f64,
    /// Every render's wall time, in order.
    pub render_seconds: Vec<f64>,
    pub render_seconds_best: f64,
    pub render_seconds_median: f64,
    pub mrays_per_second_best: f64,
    pub mrays_per_second_median: f64,
    /// Rays of one render (all kinds).
    pub rays: u64,
    /// Pixels whose centre ray hit something (with spp = 1 only).
    pub hits: Option<u64>,
    pub work_per_ray: WorkPerRay,
    /// Intersection calls that gave up at a work cap, in one render.
    pub cap_hits: u64,
    pub primitives: usize,
    pub geometry_bytes: usize,
    pub bvh_bytes: usize,
    /// Best Mrays/s over the same method's at the fewest threads measured.
    pub speedup: Option<f64>,
    /// Best Mrays/s over embree-ref's with single rays (`--packet 1`, `rtcIntersect1`) at the
    /// same thread count.
    pub ratio_to_embree_packet1: Option<f64>,
    /// Best Mrays/s over embree-ref's with packets of 8 rays (`--packet 8`, `rtcIntersect8`)
    /// at the same thread count.
    pub ratio_to_embree_packet8: Option<f64>,
}

/// The renderer's work counters divided by the rays traced.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct WorkPerRay {
    pub nodes_visited: f64,
    pub patches_split: f64,
    pub clip_iterations: f64,
    pub newton_iterations: f64,
    pub triangles_tested: f64,
    /// `Work::total`: every counted unit.
    pub total: f64,
}

/// What embree-ref printed for one thread count and packet size.
#[derive(Debug, Serialize)]
pub struct EmbreeRun {
    /// Rays per Embree call: 1 (`--packet 1`, `rtcIntersect1`) or 8 (`--packet 8`,
    /// `rtcIntersect8` on blocks of 4×2 pixels).
    pub packet: u32,
    /// OMP_NUM_THREADS given, and the thread count embree-ref reported.
    pub threads: u32,
    pub reported_threads: Option<u32>,
    pub triangles: Option<u64>,
    /// Tessellation plus BVH build.
    pub build_seconds: Option<f64>,
    /// Vertices and indices (embree-ref does not count its BVH).
    pub geometry_bytes: Option<u64>,
    pub hits: Option<u64>,
    /// Best of `--repeat` passes.
    pub trace_seconds: f64,
    pub mrays_per_second: f64,
    /// Mrays/s over the same packet size's at the fewest threads measured.
    pub speedup: Option<f64>,
    /// Mrays/s over embree-ref's with single rays at the same thread count.
    pub ratio_to_embree_packet1: Option<f64>,
    /// Mrays/s over embree-ref's with packets of 8 at the same thread count.
    pub ratio_to_embree_packet8: Option<f64>,
}

/// Every figure of `patchtrace bench --scaling`.
#[derive(Debug, Serialize)]
pub struct ScalingReport {
    pub machine: Machine,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub integrator: String,
    pub repeat: u32,
    pub threads: u32,
    pub tolerance: f64,
    pub tess_grid: u32,
    /// `--tess-tolerance`, if the tessellation was adaptive.
    pub tess_tolerance: Option<f64>,
    pub patches_per_set: usize,
    pub rows: Vec<ScalingRow>,
    /// embree-ref on every grid, one entry per grid and packet size (empty without
    /// --embree).
    pub embree: Vec<ScalingEmbreeRow>,
    /// Methods (and embree-ref) left out of a step, and why.
    pub skipped: Vec<String>,
}

/// One method on one k×k grid.
#[derive(Debug, Serialize)]
pub struct ScalingRow {
    pub grid: u32,
    pub copies: u32,
    pub patches: usize,
    pub method: String,
    pub build_seconds: f64,
    pub render_seconds_best: f64,
    /// The time to a first image: the build and the best render.
    pub build_plus_render_seconds: f64,
    pub mrays_per_second_best: f64,
    pub mrays_per_second_median: f64,
    pub rays: u64,
    pub hits: Option<u64>,
    pub work_per_ray: WorkPerRay,
    pub geometry_bytes: usize,
    pub bvh_bytes: usize,
}

/// embree-ref with one packet size on one k×k grid: its figures, or why it was not run.
#[derive(Debug, Serialize)]
pub struct ScalingEmbreeRow {
    pub grid: u32,
    pub copies: u32,
    pub patches: usize,
    /// Rays per Embree call, as in [`EmbreeRun::packet`].
    pub packet: u32,
    /// Triangles at `--tess-grid` quads per patch side.
    pub triangles: u64,
    /// The peak memory estimated beforehand: geometry, BVH and build scratch.
    pub estimated_bytes: u64,
    /// Why embree-ref was not run on this grid (the figures below are then absent).
    pub skipped: Option<String>,
    /// Tessellation plus BVH build.
    pub build_seconds: Option<f64>,
    /// The best of `--repeat` passes.
    pub render_seconds_best: Option<f64>,
    /// The time to a first image: tessellation, BVH build and the best pass.
    pub build_plus_render_seconds: Option<f64>,
    pub mrays_per_second_best: Option<f64>,
    /// Vertices and indices as embree-ref prints them (its BVH not counted).
    pub geometry_bytes: Option<u64>,
    pub hits: Option<u64>,
}

/// The CPU, core count and load of this machine, now.
pub fn machine() -> Machine {
    let cpu = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    });
    let load_average = std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| {
        let v: Vec<f64> = s
            .split_whitespace()
            .take(3)
            .filter_map(|x| x.parse().ok())
            .collect();
        <[f64; 3]>::try_from(v).ok()
    });
    Machine {
        cpu,
        logical_cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        load_average,
    }
}

/// Speed-ups against the fewest threads, and ratios against embree-ref with each packet
/// size at the same thread count (for embree-ref's own runs too: its packet-8 speed-up).
pub fn fill_ratios(runs: &mut [Run], embree: &mut [EmbreeRun]) {
    let fewest = runs.iter().map(|r| r.threads).min();
    let base: HashMap<String, f64> = runs
        .iter()
        .filter(|r| Some(r.threads) == fewest)
        .map(|r| (r.method.clone(), r.mrays_per_second_best))
        .collect();
    // embree-ref's Mrays/s by packet size and thread count, before its runs are borrowed
    // mutably.
    let peer: HashMap<(u32, u32), f64> = embree
        .iter()
        .map(|e| ((e.packet, e.threads), e.mrays_per_second))
        .collect();
    let ratio = |mrays: f64, packet: u32, threads: u32| {
        peer.get(&(packet, threads))
            .filter(|&&p| p > 0.0)
            .map(|&p| mrays / p)
    };
    for r in runs.iter_mut() {
        if Some(r.threads) != fewest
            && let Some(&b) = base.get(&r.method)
            && b > 0.0
        {
            r.speedup = Some(r.mrays_per_second_best / b);
        }
        r.ratio_to_embree_packet1 = ratio(r.mrays_per_second_best, 1, r.threads);
        r.ratio_to_embree_packet8 = ratio(r.mrays_per_second_best, 8, r.threads);
    }
    let fewest = embree.iter().map(|e| e.threads).min();
    for e in embree.iter_mut() {
        if Some(e.threads) != fewest
            && let Some(&b) = fewest.and_then(|f| peer.get(&(e.packet, f)))
            && b > 0.0
        {
            e.speedup = Some(e.mrays_per_second / b);
        }
        e.ratio_to_embree_packet1 = ratio(e.mrays_per_second, 1, e.threads);
        e.ratio_to_embree_packet8 = ratio(e.mrays_per_second, 8, e.threads);
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A run of `method` at `mrays` Mrays/s, everything else minimal (also for the table's
    /// tests).
    pub(crate) fn run(method: &str, threads: u32, mrays: f64) -> Run {
        Run {
            method: method.into(),
            threads,
            build_seconds: 0.0,
            render_seconds: vec![1.0],
            render_seconds_best: 1.0,
            render_seconds_median: 1.0,
            mrays_per_second_best: mrays,
            mrays_per_second_median: mrays,
            rays: 1,
            hits: None,
            work_per_ray: WorkPerRay::default(),
            cap_hits: 0,
            primitives: 1,
            geometry_bytes: 1,
            bvh_bytes: 1,
            speedup: None,
            ratio_to_embree_packet1: None,
            ratio_to_embree_packet8: None,
        }
    }

    /// An embree-ref run with packets of `packet` at `mrays` Mrays/s.
    pub(crate) fn embree(packet: u32, threads: u32, mrays: f64) -> EmbreeRun {
        EmbreeRun {
            packet,
            threads,
            reported_threads: Some(threads),
            triangles: None,
            build_seconds: None,
            geometry_bytes: None,
            hits: None,
            trace_seconds: 1.0,
            mrays_per_second: mrays,
            speedup: None,
            ratio_to_embree_packet1: None,
            ratio_to_embree_packet8: None,
        }
    }

    #[test]
    fn ratios_are_to_each_packet_size_at_the_same_thread_count() {
        let mut runs = vec![run("subdivision", 1, 6.0), run("subdivision", 2, 12.0)];
        let mut peer = vec![
            embree(1, 1, 10.0),
            embree(8, 1, 15.0),
            embree(1, 2, 20.0),
            embree(8, 2, 40.0),
        ];
        fill_ratios(&mut runs, &mut peer);
        let close = |a: Option<f64>, b: f64| (a.unwrap() - b).abs() < 1e-12;
        assert!(close(runs[0].ratio_to_embree_packet1, 0.6));
        assert!(close(runs[0].ratio_to_embree_packet8, 0.4));
        assert!(close(runs[1].ratio_to_embree_packet1, 0.6));
        assert!(close(runs[1].ratio_to_embree_packet8, 0.3));
        assert_eq!(runs[0].speedup, None);
        assert!(close(runs[1].speedup, 2.0));
        // embree-ref's own rows: 1.00 to itself, its packets' gain over single rays, and
        // each packet size's speed-up over the same packet size at one thread.
        assert!(close(peer[0].ratio_to_embree_packet1, 1.0));
        assert!(close(peer[0].ratio_to_embree_packet8, 10.0 / 15.0));
        assert!(close(peer[1].ratio_to_embree_packet1, 1.5));
        assert!(close(peer[1].ratio_to_embree_packet8, 1.0));
        assert!(close(peer[3].ratio_to_embree_packet1, 2.0));
        assert_eq!((peer[0].speedup, peer[1].speedup), (None, None));
        assert!(close(peer[2].speedup, 2.0));
        assert!(close(peer[3].speedup, 40.0 / 15.0));
    }

    #[test]
    fn no_peer_run_no_ratio() {
        // embree-ref measured at 1 thread only, and with single rays only.
        let mut runs = vec![run("clipping", 1, 6.0), run("clipping", 2, 12.0)];
        let mut peer = vec![embree(1, 1, 12.0)];
        fill_ratios(&mut runs, &mut peer);
        assert_eq!(runs[0].ratio_to_embree_packet1, Some(0.5));
        assert_eq!(runs[0].ratio_to_embree_packet8, None);
        assert_eq!(runs[1].ratio_to_embree_packet1, None);
        assert_eq!(runs[1].ratio_to_embree_packet8, None);
        let mut runs = vec![run("clipping", 1, 6.0)];
        fill_ratios(&mut runs, &mut []);
        assert_eq!(runs[0].ratio_to_embree_packet1, None);
    }
}
