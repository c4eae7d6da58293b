//! embree-ref, the Embree-based reference tracer, run on the bench's view and on the
//! `--scaling` grids.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context as _, bail};
use glam::{DVec2, DVec3};
use patchtrace_patch::{BezierPatch, write_bpt};
use patchtrace_render::accel::{BudgetSource, DEFAULT_MEMORY_FRACTION, human_bytes};
use patchtrace_render::{Camera, MemoryBudget, Scene};

use super::report::EmbreeRun;
use super::scenes::TempDir;

/// The packet sizes embree-ref is run with: single rays (`--packet 1`, `rtcIntersect1`) and
/// packets of 8 (`--packet 8`, `rtcIntersect8` on blocks of 4×2 pixels, Embree's fastest path
/// for coherent camera rays), in the order they are run.
pub const PACKETS: [u32; 2] = [1, 8];

/// Bytes per triangle of Embree's BVH and its build's scratch, on top of the geometry:
/// embree-ref's peak resident size was 124 B per triangle on 960 teapots at 64×64 (7.9 M
/// triangles, `RTC_BUILD_QUALITY_HIGH`), 18 B of them its vertex and index buffers; rounded up.
const EMBREE_BVH_BYTES_PER_TRIANGLE: u64 = 112;

/// What embree-ref will allocate for a scene, known from its patch count and grid alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EmbreeEstimate {
    pub triangles: u64,
    pub vertices: u64,
    /// Vertices and indices, as embree-ref computes the `geometry_bytes` it prints.
    pub geometry_bytes: u64,
    /// Geometry plus [`EMBREE_BVH_BYTES_PER_TRIANGLE`] per triangle: the peak to expect.
    pub peak_bytes: u64,
}

impl EmbreeEstimate {
    /// embree-ref tessellates every patch into a `grid`×`grid` grid of quads with its own
    /// (grid + 1)² vertices (3 f32, 12 B each) and 2·grid² triangles (3 u32 indices, 12 B each).
    pub fn new(patches: usize, grid: u32) -> Self {
        let patches = patches as u64;
        let n = u64::from(grid);
        let triangles = patches * n * n * 2;
        let vertices = patches * (n + 1) * (n + 1);
        let geometry_bytes = 12 * vertices + 12 * triangles;
        Self {
            triangles,
            vertices,
            geometry_bytes,
            peak_bytes: geometry_bytes + EMBREE_BVH_BYTES_PER_TRIANGLE * triangles,
        }
    }

    /// Why embree-ref should not be run, if it should not: its estimated peak is over
    /// `budget`, or its 32-bit vertex indices and primitive ids cannot number the vertices
    /// and triangles.
    pub fn refusal(&self, budget: &MemoryBudget) -> Option<String> {
        if self.vertices.max(self.triangles) > u64::from(u32::MAX) {
            return Some(format!(
                "would have {} vertices and {} triangles, more than its 32-bit indices can number",
                self.vertices, self.triangles
            ));
        }
        let limit = budget.limit.filter(|&l| self.peak_bytes > l)?;
        let allowed = match budget.source {
            BudgetSource::Available(available) => format!(
                "{:.0} % of the {} available is {} (--max-memory sets the limit)",
                100.0 * DEFAULT_MEMORY_FRACTION,
                human_bytes(available),
                human_bytes(limit)
            ),
            BudgetSource::Scene => format!(
                "the scene's render.max_memory allows {}",
                human_bytes(limit)
            ),
            BudgetSource::Given | BudgetSource::Unknown => {
                format!("--max-memory allows {}", human_bytes(limit))
            }
        };
        Some(format!(
            "would need {} ({} triangles: {} of vertices and indices, the rest BVH and build), \
             but {allowed}",
            human_bytes(self.peak_bytes),
            self.triangles,
            human_bytes(self.geometry_bytes)
        ))
    }
}

/// embree-ref, ready to trace the scene's patches: they are written in world space to one
/// temporary `.bpt` (so object transforms, deformations and several objects all reach it)
/// and the camera is passed as eye, look, up and fov.
pub struct EmbreeRef {
    binary: PathBuf,
    _dir: TempDir,
    model: PathBuf,
    view: Vec<String>,
    width: u32,
    height: u32,
    tess_grid: u32,
}

/// Eye, a look-at point, the film's up vector and the vertical field of view in degrees
/// that give `camera`'s rays in embree-ref's convention (the one `Camera` implements). The
/// camera keeps only its frame, so they are read back from the rays through the film's
/// centre and top edge: d_top = normalise(f + u·tan(fov/2)).
fn camera_view(camera: &Camera) -> (DVec3, DVec3, DVec3, f64) {
    let forward = camera.forward();
    let top = camera
        .ray(0, 0, DVec2::new(0.5 * f64::from(camera.width), 0.0))
        .dir;
    let up = (top - forward * top.dot(forward)).normalize_or(DVec3::Z);
    // atan2(|a × b|, a · b): accurate for any angle.
    let half = top.cross(forward).length().atan2(top.dot(forward));
    (
        camera.eye,
        camera.eye + forward,
        up,
        2.0 * half.to_degrees(),
    )
}

/// Every patch of `scene`, object after object, as `.bpt` in `path`: the scene's patches are
/// in world space already, so embree-ref sees what the renderer traces. Returns how many.
pub fn write_world_bpt(scene: &Scene, path: &Path) -> anyhow::Result<usize> {
    let patches: Vec<BezierPatch> = scene
        .objects
        .iter()
        .flat_map(|o| o.patches.iter().cloned())
        .collect();
    let mut file =
        std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    write_bpt(&patches, &mut file).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(patches.len())
}

impl EmbreeRef {
    pub fn prepare(binary: &Path, scene: &Scene, tess_grid: u32) -> anyhow::Result<Self> {
        let dir = TempDir::new("embree")?;
        let model = dir.0.join("scene.bpt");
        write_world_bpt(scene, &model)?;
        let (eye, look, up, fov) = camera_view(&scene.camera);
        // `{}` prints the shortest decimal that reads back as the same f64.
        let mut view = Vec::new();
        for (flag, values) in [
            ("--eye", eye.to_array().to_vec()),
            ("--look", look.to_array().to_vec()),
            ("--up", up.to_array().to_vec()),
            ("--fov", vec![fov]),
        ] {
            view.push(flag.to_string());
            view.extend(values.iter().map(|x| format!("{x}")));
        }
        Ok(Self {
            binary: binary.to_path_buf(),
            _dir: dir,
            model,
            view,
            width: scene.camera.width,
            height: scene.camera.height,
            tess_grid,
        })
    }

    /// Runs embree-ref with `OMP_NUM_THREADS = threads`, `--repeat repeat` and
    /// `--packet packet`.
    pub fn run(&self, threads: u32, repeat: u32, packet: u32) -> anyhow::Result<EmbreeRun> {
        let name = self.binary.display();
        let output = Command::new(&self.binary)
            .arg(&self.model)
            .args(["--tess", &self.tess_grid.to_string()])
            .args(["--width", &self.width.to_string()])
            .args(["--height", &self.height.to_string()])
            .args(&self.view)
            .args(["--repeat", &repeat.to_string()])
            .args(["--packet", &packet.to_string()])
            .env("OMP_NUM_THREADS", threads.to_string())
            .output()
            .with_context(|| format!("cannot run embree-ref {name}"))?;
        if !output.status.success() {
            let stderr = String::from_utf8_lossy(&output.stderr);
            bail!(
                "embree-ref {name} --packet {packet} failed ({}): {}",
                output.status,
                stderr.lines().next().unwrap_or("no message").trim()
            );
        }
        parse_embree(&String::from_utf8_lossy(&output.stdout), threads, packet)
            .map_err(|e| anyhow::anyhow!("embree-ref {name} --packet {packet}: {e}"))
    }
}

/// The keys of embree-ref's report that are read, each followed by its value.
const KEYS: [&str; 8] = [
    "triangles",
    "tessellate_s",
    "build_s",
    "geometry_bytes",
    "threads",
    "hits",
    "trace_s",
    "mrays_per_s",
];

/// Reads embree-ref's report: lines with `key value` pairs such as
/// `trace_s 0.03170 mrays_per_s 24.806`, the same keys with either packet size; with
/// `--packet 8` the trace line ends in `(rtcIntersect8 packets)`, which is checked, so that a
/// build that ignored the flag is not taken for packets. A value is the word after its key
/// (the model's path, printed first, may hold spaces).
fn parse_embree(stdout: &str, threads: u32, packet: u32) -> Result<EmbreeRun, String> {
    let mut values: HashMap<&str, &str> = HashMap::new();
    for line in stdout.lines() {
        let tokens: Vec<&str> = line.split_whitespace().collect();
        for pair in tokens.windows(2) {
            if KEYS.contains(&pair[0]) {
                values.insert(pair[0], pair[1]);
            }
        }
    }
    let get = |key: &str| values.get(key).copied();
    let number = |key: &str| get(key).and_then(|v| v.parse::<f64>().ok());
    let count = |key: &str| get(key).and_then(|v| v.parse::<u64>().ok());
    let mrays_per_second = number("mrays_per_s")
        .filter(|x| x.is_finite() && *x > 0.0)
        .ok_or("printed no positive mrays_per_s")?;
    let trace_seconds = number("trace_s").ok_or("printed no trace_s")?;
    let packets = stdout.contains("(rtcIntersect8 packets)");
    if packets != (packet == 8) {
        return Err(format!(
            "asked for --packet {packet}, its report says {}",
            if packets {
                "rtcIntersect8 packets"
            } else {
                "single rays"
            }
        ));
    }
    let build_seconds = match (number("tessellate_s"), number("build_s")) {
        (Some(a), Some(b)) => Some(a + b),
        _ => None,
    };
    Ok(EmbreeRun {
        packet,
        threads,
        reported_threads: get("threads").and_then(|v| v.parse().ok()),
        triangles: count("triangles"),
        build_seconds,
        geometry_bytes: count("geometry_bytes"),
        hits: count("hits"),
        trace_seconds,
        mrays_per_second,
        speedup: None,
        ratio_to_embree_packet1: None,
        ratio_to_embree_packet8: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SINGLE: &str = "model models/x.bpt patches 32 tess 64 triangles 262144\n\
                          tessellate_s 0.0300 build_s 0.0500\n\
                          geometry_bytes 4718592\n\
                          threads 2 image 1024x768 hits 250000\n\
                          trace_s 0.03170 mrays_per_s 24.806\n";

    #[test]
    fn embree_report_is_read() {
        let e = parse_embree(SINGLE, 2, 1).unwrap();
        assert_eq!(e.packet, 1);
        assert_eq!(e.threads, 2);
        assert_eq!(e.mrays_per_second, 24.806);
        assert_eq!(e.trace_seconds, 0.0317);
        assert_eq!(e.triangles, Some(262_144));
        assert_eq!(e.hits, Some(250_000));
        assert_eq!(e.reported_threads, Some(2));
        assert_eq!(e.geometry_bytes, Some(4_718_592));
        assert!((e.build_seconds.unwrap() - 0.08).abs() < 1e-12);
        assert!(parse_embree("usage: embree_ref MODEL.bpt\n", 1, 1).is_err());
        assert!(parse_embree("trace_s 0.1 mrays_per_s 0\n", 1, 1).is_err());
    }

    #[test]
    fn packet_report_is_read_and_its_mode_checked() {
        let packets = SINGLE.replace("24.806\n", "36.5 (rtcIntersect8 packets)\n");
        let e = parse_embree(&packets, 1, 8).unwrap();
        assert_eq!(e.packet, 8);
        assert_eq!(e.mrays_per_second, 36.5);
        assert_eq!(e.trace_seconds, 0.0317);
        assert_eq!(e.hits, Some(250_000));
        // Asked for one mode, the report says the other: an error, not a mislabelled figure.
        let err = parse_embree(SINGLE, 1, 8).unwrap_err();
        assert!(
            err.contains("--packet 8") && err.contains("single rays"),
            "{err}"
        );
        assert!(parse_embree(&packets, 1, 1).is_err());
        // The refined report's note does not disturb the pairs either.
        let refined = SINGLE.replace("24.806\n", "24.806 (includes f64 Newton refine)\n");
        assert_eq!(
            parse_embree(&refined, 1, 1).unwrap().mrays_per_second,
            24.806
        );
    }

    #[test]
    fn a_model_path_with_spaces_does_not_shift_the_values() {
        let text = SINGLE.replace("models/x.bpt", "my models/x 2.bpt");
        let e = parse_embree(&text, 2, 1).unwrap();
        assert_eq!(e.triangles, Some(262_144));
        assert_eq!(e.hits, Some(250_000));
    }

    #[test]
    fn estimate_matches_what_embree_ref_prints() {
        // embree-ref on the teapot at 64×64 prints `triangles 262144` and
        // `geometry_bytes 4768128`.
        let e = EmbreeEstimate::new(32, 64);
        assert_eq!(e.triangles, 262_144);
        assert_eq!(e.vertices, 32 * 65 * 65);
        assert_eq!(e.geometry_bytes, 4_768_128);
        assert_eq!(
            e.peak_bytes,
            4_768_128 + EMBREE_BVH_BYTES_PER_TRIANGLE * 262_144
        );
    }

    #[test]
    fn refusal_names_the_need_and_the_limit() {
        let e = EmbreeEstimate::new(32, 64);
        assert_eq!(e.refusal(&MemoryBudget::given(e.peak_bytes)), None);
        let unlimited = MemoryBudget {
            limit: None,
            source: BudgetSource::Unknown,
        };
        assert_eq!(e.refusal(&unlimited), None);
        let text = e.refusal(&MemoryBudget::given(1 << 20)).unwrap();
        assert!(text.starts_with("would need "), "{text}");
        assert!(text.contains("262144 triangles"), "{text}");
        assert!(text.contains("--max-memory allows 1.0 MiB"), "{text}");
        let available = MemoryBudget {
            limit: Some(1 << 20),
            source: BudgetSource::Available(5 << 20),
        };
        let text = e.refusal(&available).unwrap();
        assert!(
            text.contains("80 % of the 5.0 MiB available is 1.0 MiB"),
            "{text}"
        );
        // 101 306 patches at 256×256: 6.7 G vertices, past 32-bit indices whatever the budget;
        // 16 000 at 512×512 have 4.2 G vertices but 8.4 G triangles.
        for (patches, grid) in [(101_306, 256), (16_000, 512)] {
            let text = EmbreeEstimate::new(patches, grid)
                .refusal(&unlimited)
                .unwrap();
            assert!(
                text.starts_with("would have ") && text.contains("32-bit"),
                "{text}"
            );
        }
    }

    #[test]
    fn camera_view_gives_back_the_camera() {
        let (w, h) = (1024, 768);
        let camera = Camera::new(
            DVec3::new(0.0, -9.0, 4.0),
            DVec3::new(0.2, 0.0, 1.4),
            DVec3::Z,
            35.0,
            w,
            h,
        )
        .unwrap();
        let (eye, look, up, fov) = camera_view(&camera);
        assert!((fov - 35.0).abs() < 1e-12, "{fov}");
        let again = Camera::new(eye, look, up, fov, w, h).unwrap();
        for (x, y) in [(0, 0), (511, 383), (1023, 767), (17, 700)] {
            let a = camera.ray(x, y, DVec2::splat(0.5)).dir;
            let b = again.ray(x, y, DVec2::splat(0.5)).dir;
            // Rebuilt from a normalised frame: equal to a few ulps.
            assert!((a - b).length() < 1e-14, "{x} {y}: {a} vs {b}");
        }
    }
}
