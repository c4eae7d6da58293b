//! `patchtrace compare --convergence`: error against time, so that methods (or builds) can
//! be compared at equal error rather than at equal samples.
//!
//! A reference image of the scene is rendered by the path tracer at many samples per pixel
//! (64 × the scene's unless `--reference-spp`), with a seed of its own so that its samples
//! are independent of the measured renders'. Then every method renders the scene at each
//! spp of the series (best of `--repeat`, seed 0), and each render's relative MSE against
//! the reference ([`rel_mse`]) is reported with its time, as a table, as JSON and as a
//! log–log plot.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context as _, bail};
use patchtrace_render::{
    Accel, Color, IntegratorKind, Method, RenderOptions, Scene, new_film, render_into,
};
use rayon::ThreadPool;
use serde::{Deserialize, Serialize};

use super::plot::{Chart, Curve, PALETTE, lighter, render_png};
use crate::cli::CompareArgs;
use crate::interrupt::temporary_files;
use crate::paths::check_writable;

/// The ε of [`rel_mse`]: keeps near-black pixels from dominating the mean (an error of 0.01
/// on a pixel of 0.001 would otherwise weigh 10⁸ times one on a pixel of 1). 0.01 is the
/// value of Rousselle, Knaus and Zwicker ("Adaptive sampling and reconstruction using
/// greedy error minimization", SIGGRAPH Asia 2011), which later denoising papers reuse; the
/// teapot scene's pixels are mostly 0.05–1 in linear units, so ε matters only in the
/// darkest shadows.
pub const REL_MSE_EPSILON: f64 = 0.01;

/// Seed of the reference render; the measured renders use seed 0. A shared seed would make
/// the reference's first samples the measured render's own and understate its error.
const REFERENCE_SEED: u64 = 0x5eed;

/// Relative mean squared error of `image` against `reference` (linear colours, pixel by
/// pixel): the mean over pixels and channels of (x − ref)² / (ref² + ε), with ε =
/// [`REL_MSE_EPSILON`]. 0 for identical images.
///
/// # Panics
/// If the images differ in size (both come from films of one size).
pub fn rel_mse(image: &[Color], reference: &[Color]) -> f64 {
    assert_eq!(
        image.len(),
        reference.len(),
        "rel_mse of images of two sizes"
    );
    if image.is_empty() {
        return 0.0;
    }
    let sum: f64 = image
        .iter()
        .zip(reference)
        .map(|(x, r)| {
            let d = *x - *r;
            (d * d / (*r * *r + REL_MSE_EPSILON)).element_sum()
        })
        .sum();
    sum / (3 * image.len()) as f64
}

/// The whole measurement, as printed, written by `--json-file` and read by `--baseline`.
#[derive(Debug, Serialize, Deserialize)]
pub struct ConvergenceReport {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub threads: usize,
    /// ε of the relative MSE.
    pub epsilon: f64,
    /// Renders per point; the fastest is reported.
    pub repeat: u32,
    pub reference: ReferenceRender,
    pub methods: Vec<MethodSeries>,
}

/// How the reference image was made.
#[derive(Debug, Serialize, Deserialize)]
pub struct ReferenceRender {
    pub method: String,
    pub spp: u32,
    pub seed: u64,
    pub seconds: f64,
}

/// One method's series of renders.
#[derive(Debug, Serialize, Deserialize)]
pub struct MethodSeries {
    pub method: String,
    /// Seconds to build the method's acceleration structure (not in the points' times).
    pub build_seconds: f64,
    pub points: Vec<Point>,
}

/// One render of the series.
#[derive(Debug, Serialize, Deserialize)]
pub struct Point {
    pub spp: u32,
    /// Wall time of the fastest of the renders (the render loop only, no build, no write).
    pub seconds: f64,
    pub rel_mse: f64,
}

/// `compare --convergence`: checks every option and input, renders, then writes.
pub fn run(
    args: &CompareArgs,
    scene: &Scene,
    scene_name: String,
    pool: &ThreadPool,
) -> anyhow::Result<()> {
    let c = &args.convergence;
    let spp_series = spp_series(&c.spp, scene.spp);
    let reference_spp = match c.reference_spp {
        Some(n) => n,
        None => scene.spp.checked_mul(64).context(
            "the scene's spp × 64 overflows; give the reference's samples with --reference-spp",
        )?,
    };
    let (width, height) = (scene.camera.width, scene.camera.height);
    for spp in spp_series.iter().chain([&reference_spp]) {
        patchtrace_render::scene::check_film_limits(width, height, *spp)
            .map_err(anyhow::Error::msg)?;
    }
    let reference_method = match args.against {
        Some(Method::Reference) => bail!(
            "--against reference: the f64 oracle traces camera rays only and cannot render the path-traced reference; name a rendering method"
        ),
        Some(m) => m,
        None => args.methods[0],
    };
    for path in [&c.json_file, &c.plot].into_iter().flatten() {
        check_writable(path)?;
    }
    if let Some(plot) = &c.plot {
        check_extension(plot, "png", "--plot")?;
    }
    let plot_size = c.plot_size.unwrap_or((800, 600));
    if c.plot.is_some() {
        super::plot::check_size(plot_size.0, plot_size.1)
            .map_err(|e| anyhow::anyhow!("--plot-size: {e}"))?;
    }
    let baseline = c.baseline.as_deref().map(read_baseline).transpose()?;
    let budget = args.accel.budget(scene.max_memory);
    let mut methods: Vec<Method> = Vec::new();
    for &m in &args.methods {
        if !methods.contains(&m) {
            methods.push(m);
        }
    }
    for &method in methods.iter().chain([&reference_method]) {
        let options = args.accel.options(method);
        budget.check(method.name(), &Accel::estimate(&scene.objects, &options))?;
    }

    let repeat = c.repeat.unwrap_or(3);
    let say = |text: String| {
        if !args.quiet {
            eprintln!("patchtrace compare: {text}");
        }
    };
    let options = |spp, seed| RenderOptions {
        integrator: IntegratorKind::Shaded,
        spp,
        seed,
        ..RenderOptions::default()
    };

    say(format!(
        "reference: {width}x{height}, {reference_spp} spp, {}",
        reference_method.name()
    ));
    let reference_options = options(reference_spp, REFERENCE_SEED);
    let (reference, reference_seconds) = pool.install(|| {
        let accel = Accel::for_scene(scene, &args.accel.options(reference_method));
        let mut film = new_film(scene, &reference_options);
        let t = Instant::now();
        render_into(scene, &accel, &reference_options, &mut film);
        (film.color, t.elapsed().as_secs_f64())
    });

    let mut series = Vec::new();
    for &method in &methods {
        say(format!(
            "{}: spp {:?}, best of {repeat}",
            method.name(),
            spp_series
        ));
        let measured = pool.install(|| {
            let t = Instant::now();
            let accel = Accel::for_scene(scene, &args.accel.options(method));
            let build_seconds = t.elapsed().as_secs_f64();
            let points = spp_series
                .iter()
                .map(|&spp| {
                    let options = options(spp, 0);
                    let mut film = new_film(scene, &options);
                    let mut best = f64::INFINITY;
                    for _ in 0..repeat {
                        let t = Instant::now();
                        render_into(scene, &accel, &options, &mut film);
                        best = best.min(t.elapsed().as_secs_f64());
                    }
                    Point {
                        spp,
                        seconds: best,
                        rel_mse: rel_mse(&film.color, &reference),
                    }
                })
                .collect();
            MethodSeries {
                method: method.name().into(),
                build_seconds,
                points,
            }
        });
        series.push(measured);
    }

    let report = ConvergenceReport {
        scene: scene_name,
        width,
        height,
        threads: pool.current_num_threads(),
        epsilon: REL_MSE_EPSILON,
        repeat,
        reference: ReferenceRender {
            method: reference_method.name().into(),
            spp: reference_spp,
            seed: REFERENCE_SEED,
            seconds: reference_seconds,
        },
        methods: series,
    };
    // Everything is encoded before anything is written, so a failure leaves no file.
    let json = serde_json::to_string_pretty(&report)? + "\n";
    let png = match &c.plot {
        Some(_) => Some(
            render_png(&chart(&report, baseline.as_ref()), plot_size.0, plot_size.1)
                .map_err(anyhow::Error::msg)?,
        ),
        None => None,
    };
    if let Some(path) = &c.json_file {
        temporary_files()
            .write_file(path, json.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let (Some(path), Some(png)) = (&c.plot, png) {
        temporary_files()
            .write_file(path, &png)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if args.json {
        print!("{json}");
    } else {
        print!("{}", table(&report));
    }
    Ok(())
}

/// The spp of the series: `given`, sorted, or 1, 2, 4, … up to `scene_spp` (which ends the
/// series even when it is not a power of two).
fn spp_series(given: &[u32], scene_spp: u32) -> Vec<u32> {
    if !given.is_empty() {
        let mut series = given.to_vec();
        series.sort_unstable();
        series.dedup();
        return series;
    }
    let mut series: Vec<u32> = std::iter::successors(Some(1u32), |s| s.checked_mul(2))
        .take_while(|&s| s < scene_spp)
        .collect();
    series.push(scene_spp.max(1));
    series
}

fn check_extension(path: &Path, ext: &str, flag: &str) -> anyhow::Result<()> {
    let ok = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case(ext));
    if !ok {
        bail!("{flag} {}: expected a .{ext} file", path.display());
    }
    Ok(())
}

/// The report of an earlier `--json-file`.
fn read_baseline(path: &Path) -> anyhow::Result<ConvergenceReport> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("--baseline: cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "--baseline {}: not a report of compare --convergence --json-file",
            path.display()
        )
    })
}

/// The plot: this run's curves, then the baseline's, dashed and lighter.
fn chart(report: &ConvergenceReport, baseline: Option<&ConvergenceReport>) -> Chart {
    let curve = |m: &MethodSeries, i: usize, old: bool| Curve {
        label: if old {
            format!("{} (baseline)", m.method)
        } else {
            m.method.clone()
        },
        color: if old {
            lighter(PALETTE[i % PALETTE.len()])
        } else {
            PALETTE[i % PALETTE.len()]
        },
        dashed: old,
        points: m
            .points
            .iter()
            .map(|p| (p.seconds, p.rel_mse, p.spp.to_string()))
            .collect(),
    };
    let mut curves: Vec<Curve> = report
        .methods
        .iter()
        .enumerate()
        .map(|(i, m)| curve(m, i, false))
        .collect();
    if let Some(old) = baseline {
        for m in &old.methods {
            // A baseline method takes the colour of the same method now, if it is here.
            let i = report
                .methods
                .iter()
                .position(|n| n.method == m.method)
                .unwrap_or(report.methods.len() + curves.len());
            curves.push(curve(m, i, true));
        }
    }
    Chart {
        x_title: "seconds".into(),
        y_title: format!("relMSE (eps {})", report.epsilon),
        curves,
    }
}

/// The report as a table.
fn table(report: &ConvergenceReport) -> String {
    let r = &report.reference;
    let mut out = format!(
        "Convergence of {} at {}x{}, {} threads, best of {}\n\
         reference: {} at {} spp (seed {}), {:.2} s\n\
         relMSE = mean over pixels and channels of (x - ref)^2 / (ref^2 + {})\n\n",
        report.scene,
        report.width,
        report.height,
        report.threads,
        report.repeat,
        r.method,
        r.spp,
        r.seed,
        r.seconds,
        report.epsilon
    );
    out += &format!(
        "{:<14}{:>8}{:>12}{:>14}{:>16}\n",
        "method", "spp", "seconds", "relMSE", "relMSE x s"
    );
    for m in &report.methods {
        for p in &m.points {
            // relMSE × time is constant for an unbiased estimator whose variance falls as
            // 1/spp: the figure of merit to compare at equal error (lower is better).
            out += &format!(
                "{:<14}{:>8}{:>12.4}{:>14.4e}{:>16.4e}\n",
                m.method,
                p.spp,
                p.seconds,
                p.rel_mse,
                p.rel_mse * p.seconds
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random image.
    fn image(n: usize, seed: u64) -> Vec<Color> {
        let mut s = patchtrace_render::Sampler::new(0, 0, 0, seed);
        (0..n)
            .map(|_| Color::new(s.next_1d(), s.next_1d(), s.next_1d()))
            .collect()
    }

    #[test]
    fn rel_mse_of_an_image_with_itself_is_zero() {
        let a = image(100, 1);
        assert_eq!(rel_mse(&a, &a), 0.0);
        assert_eq!(rel_mse(&[], &[]), 0.0);
    }

    /// Noise of amplitude k adds error growing with k (as k² for small k).
    #[test]
    fn rel_mse_grows_with_noise() {
        let reference = image(1000, 1);
        let noise = image(1000, 2);
        let noisy = |k: f64| -> Vec<Color> {
            reference
                .iter()
                .zip(&noise)
                .map(|(r, n)| *r + k * (*n - Color::splat(0.5)))
                .collect()
        };
        let errors: Vec<f64> = [0.01, 0.02, 0.1, 0.5]
            .iter()
            .map(|&k| rel_mse(&noisy(k), &reference))
            .collect();
        assert!(errors[0] > 0.0);
        assert!(errors.windows(2).all(|w| w[1] > w[0]), "{errors:?}");
        // Doubling the amplitude quadruples each term exactly, up to rounding.
        assert!((errors[1] / errors[0] - 4.0).abs() < 1e-9, "{errors:?}");
    }

    /// One pixel's error by the definition: (x − r)² / (r² + ε) averaged over channels.
    #[test]
    fn rel_mse_by_hand() {
        let x = [Color::new(1.0, 0.0, 0.5)];
        let r = [Color::new(0.5, 0.0, 0.5)];
        let expected = 0.25 / (0.25 + REL_MSE_EPSILON) / 3.0;
        assert!((rel_mse(&x, &r) - expected).abs() < 1e-15);
    }

    #[test]
    fn spp_series_doubles_up_to_the_scene() {
        assert_eq!(spp_series(&[], 16), [1, 2, 4, 8, 16]);
        assert_eq!(spp_series(&[], 12), [1, 2, 4, 8, 12]);
        assert_eq!(spp_series(&[], 1), [1]);
        assert_eq!(spp_series(&[8, 2, 2], 16), [2, 8]);
    }
}
