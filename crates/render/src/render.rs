//! The render loop: the image is cut into 16×16 tiles rendered in parallel by rayon; every
//! pixel's samples depend only on (pixel, sample, seed), and tiles are gathered in order, so
//! the image is bit-identical for any number of threads.

use glam::DVec2;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use patchtrace_patch::{Ray, Work};
use rayon::prelude::*;

use crate::accel::Accel;
use crate::camera::Footprint;
use crate::film::{Aov, Film};
use crate::integrator::{Context, IntegratorKind, heat_color};
use crate::material::Color;
use crate::sampler::{Sampler, r2_point};
use crate::scene::Scene;
use crate::stats::RenderCounters;

const TILE: u32 = 16;

/// What to render, beyond the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    pub integrator: IntegratorKind,
    pub spp: u32,
    pub seed: u64,
    /// Pixel window `[x0, x1) × [y0, y1)` of the full image (see [`crop_window`]).
    pub window: Option<[u32; 4]>,
    /// Fill every AOV from a pixel-centre ray (traced in addition to the samples when
    /// spp > 1). Without it only `cost` is filled (and, for spp = 1, everything).
    pub aovs: bool,
    /// Show a progress bar on stderr (only drawn when stderr is a terminal).
    pub progress: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            integrator: IntegratorKind::Shaded,
            spp: 1,
            seed: 0,
            window: None,
            aovs: false,
            progress: false,
        }
    }
}

/// The pixel window of a crop given as fractions `[x0, x1, y0, y1]` of the image, rounded
/// like pbrt's crop window (pixel k is included when its left/top edge lies in
/// `[⌈x0·W⌉, ⌈x1·W⌉)`). `None` for fractions outside [0, 1], reversed or empty windows.
pub fn crop_window(width: u32, height: u32, crop: [f64; 4]) -> Option<[u32; 4]> {
    let [x0, x1, y0, y1] = crop;
    if !crop.iter().all(|c| (0.0..=1.0).contains(c)) || x0 >= x1 || y0 >= y1 {
        return None;
    }
    let px = |f: f64, n: u32| (f * f64::from(n)).ceil() as u32;
    let w = [px(x0, width), px(x1, width), px(y0, height), px(y1, height)];
    (w[0] < w[1] && w[2] < w[3]).then_some(w)
}

/// Renders `scene` through `accel` (the calling rayon pool sets the thread count).
pub fn render(scene: &Scene, accel: &Accel, options: &RenderOptions) -> (Film, RenderCounters) {
    let mut film = new_film(scene, options);
    let counters = render_into(scene, accel, options, &mut film);
    (film, counters)
}

/// The pixels rendered, `[x0, x1, y0, y1]`: the crop window, or the camera's whole image.
fn window(scene: &Scene, options: &RenderOptions) -> [u32; 4] {
    let camera = &scene.camera;
    options
        .window
        .unwrap_or([0, camera.width, 0, camera.height])
}

/// The film [`render`] fills: the camera's image, or its crop window.
pub fn new_film(scene: &Scene, options: &RenderOptions) -> Film {
    let camera = &scene.camera;
    let [wx0, wx1, wy0, wy1] = window(scene, options);
    Film::new(camera.width, camera.height, wx0, wy0, wx1 - wx0, wy1 - wy0)
}

/// [`render`] into a film from [`new_film`] with the same scene and options (every pixel is
/// overwritten), so that repeated renders reuse its memory: first touching the 47 MB of a
/// 1024×768 film costs 14–20 ms, a sixth of a 2-thread depth render of the teapot.
///
/// # Panics
/// If `film` is not the size `new_film` gives.
pub fn render_into(
    scene: &Scene,
    accel: &Accel,
    options: &RenderOptions,
    film: &mut Film,
) -> RenderCounters {
    let camera = &scene.camera;
    let [wx0, wx1, wy0, wy1] = window(scene, options);
    assert!(
        (film.x0, film.y0, film.width, film.height) == (wx0, wy0, wx1 - wx0, wy1 - wy0),
        "render_into: the film does not match the scene's window"
    );

    let radius = 0.5 * scene.bounds.diagonal();
    let distance = (scene.bounds.center() - camera.eye).length();
    let ctx = Context {
        scene,
        accel,
        kind: options.integrator,
        ao_distance: radius,
        depth_range: ((distance - radius).max(0.0), distance + radius),
    };

    let tile_count = (wx1 - wx0).div_ceil(TILE) as u64 * (wy1 - wy0).div_ceil(TILE) as u64;
    let bar = if options.progress {
        let bar = ProgressBar::with_draw_target(Some(tile_count), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar
    } else {
        ProgressBar::hidden()
    };
    let exposure = scene.exposure.exp2();
    let footprints: Vec<Footprint> = accel
        .top_boxes()
        .iter()
        .map(|b| camera.footprint(b))
        .collect();
    // Bands of TILE rows are contiguous in the film: each band's tiles render in parallel
    // and the band copies them into its own rows, so no thread waits on a serial assembly
    // of the image (which took 10–20 ms of a 100 ms render at 1024×768).
    let width = (wx1 - wx0) as usize;
    let band_len = width * TILE as usize;
    let band_counters: Vec<RenderCounters> = film
        .color
        .par_chunks_mut(band_len)
        .zip(film.aov.par_chunks_mut(band_len))
        .enumerate()
        .map(|(band, (colors, aovs))| {
            let ty = wy0 + band as u32 * TILE;
            let tiles: Vec<[u32; 4]> = (wx0..wx1)
                .step_by(TILE as usize)
                .map(|tx| [tx, (tx + TILE).min(wx1), ty, (ty + TILE).min(wy1)])
                .collect();
            let results: Vec<(Vec<(Color, Aov)>, RenderCounters)> = tiles
                .par_iter()
                .map(|tile| {
                    // Separate code for one centred sample: when one function served both,
                    // the jitter of the R₂ sequence was computed for every pixel and dropped
                    // (27 of the tessellation method's 1 436 instructions per camera ray).
                    let r = if options.spp > 1 {
                        render_tile::<true>(&ctx, options, *tile, &footprints, exposure)
                    } else {
                        render_tile::<false>(&ctx, options, *tile, &footprints, exposure)
                    };
                    bar.inc(1);
                    r
                })
                .collect();
            let mut counters = RenderCounters::default();
            for (tile, (pixels, c)) in tiles.iter().zip(results) {
                counters += c;
                let mut k = 0;
                for y in tile[2]..tile[3] {
                    for x in tile[0]..tile[1] {
                        let i = (y - ty) as usize * width + (x - wx0) as usize;
                        (colors[i], aovs[i]) = pixels[k];
                        k += 1;
                    }
                }
            }
            counters
        })
        .collect();
    bar.finish_and_clear();
    let mut counters = RenderCounters::default();
    for c in band_counters {
        counters += c;
    }
    if options.integrator == IntegratorKind::Cost {
        colour_cost(film);
    }
    counters
}

/// Renders one tile; `JITTERED`: spp > 1 samples placed by the R₂ sequence, otherwise one
/// sample through each pixel centre.
///
/// Camera rays of a tile outside the film footprints of all the BVH's top boxes
/// ([`Accel::top_boxes`], [`Camera::footprint`], computed once per render) miss all
/// geometry: they are resolved without a BVH query, with the same (empty) hit and work the
/// query would have given. A simple form of frustum culling for coherent camera rays
/// (Reshetov, Soupikov, Hurley, "Multi-level ray tracing algorithm", SIGGRAPH 2005).
///
/// [`Camera::footprint`]: crate::camera::Camera::footprint
fn render_tile<const JITTERED: bool>(
    ctx: &Context,
    options: &RenderOptions,
    [x0, x1, y0, y1]: [u32; 4],
    footprints: &[Footprint],
    exposure: f64,
) -> (Vec<(Color, Aov)>, RenderCounters) {
    let camera = &ctx.scene.camera;
    let rect = [x0, x1, y0, y1].map(f64::from);
    let may_hit = footprints.iter().any(|f| f.may_meet(rect));
    let intersect = |ray: &Ray, work: &mut Work| {
        if may_hit {
            ctx.accel.intersect(ray, work)
        } else {
            None
        }
    };
    let spp = if JITTERED { options.spp } else { 1 };
    let mut counters = RenderCounters::default();
    let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    for y in y0..y1 {
        for x in x0..x1 {
            // A per-pixel toroidal shift of the R₂ sequence: low discrepancy within the
            // pixel, no correlation between pixels. Sample index u32::MAX is reserved for it.
            let shift = if JITTERED {
                Sampler::new(x, y, u32::MAX, options.seed).next_2d()
            } else {
                DVec2::ZERO
            };
            let mut sum = Color::ZERO;
            let mut pixel_work = Work::default();
            let mut aov = Aov::default();
            for s in 0..spp {
                let offset = if JITTERED {
                    r2_point(s, shift)
                } else {
                    DVec2::splat(0.5)
                };
                let mut sampler = Sampler::new(x, y, s, options.seed);
                let ray = camera.ray(x, y, offset);
                let mut work = Work::default();
                let hit = intersect(&ray, &mut work);
                pixel_work += work;
                if !JITTERED {
                    // The one sample is the centre ray of the AOVs.
                    aov.record(hit.as_ref());
                }
                let c = ctx.sample(&ray, hit.as_ref(), &work, &mut sampler, &mut counters);
                // A NaN or ∞ sample (never expected) must not poison the pixel.
                if c.is_finite() {
                    sum += c;
                }
            }
            let mut camera_rays = spp;
            if JITTERED && options.aovs {
                let ray = camera.ray(x, y, DVec2::splat(0.5));
                let hit = intersect(&ray, &mut pixel_work);
                camera_rays += 1;
                aov.record(hit.as_ref());
            }
            counters.rays.camera += u64::from(camera_rays);
            if !may_hit {
                counters.rays.camera_culled += u64::from(camera_rays);
            }
            counters.work += pixel_work;
            aov.cost = pixel_work.total() as f32 / camera_rays as f32;
            // Exposure is a property of the shaded image, not of the debug views.
            let scale = if ctx.kind == IntegratorKind::Shaded {
                exposure
            } else {
                1.0
            };
            let mean = if JITTERED { sum / f64::from(spp) } else { sum };
            pixels.push((mean * scale, aov));
        }
    }
    (pixels, counters)
}

/// Replaces the colours by a heat map of the cost AOV on a log scale, normalised by the
/// 99th percentile so that a few grazing pixels do not wash out the rest.
fn colour_cost(film: &mut Film) {
    let mut costs: Vec<f32> = film
        .aov
        .iter()
        .map(|a| a.cost)
        .filter(|c| *c > 0.0)
        .collect();
    if costs.is_empty() {
        return;
    }
    costs.sort_by(f32::total_cmp);
    let p99 = f64::from(costs[(costs.len() - 1) * 99 / 100]).max(1.0);
    for (c, a) in film.color.iter_mut().zip(&film.aov) {
        *c = heat_color((1.0 + f64::from(a.cost)).ln() / (1.0 + p99).ln());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_windows() {
        assert_eq!(
            crop_window(64, 48, [0.0, 1.0, 0.0, 1.0]),
            Some([0, 64, 0, 48])
        );
        assert_eq!(
            crop_window(64, 48, [0.25, 0.5, 0.5, 1.0]),
            Some([16, 32, 24, 48])
        );
        assert_eq!(crop_window(64, 48, [0.5, 0.25, 0.0, 1.0]), None);
        assert_eq!(crop_window(64, 48, [0.0, 1.5, 0.0, 1.0]), None);
        assert_eq!(
            crop_window(64, 48, [0.0, 0.001, 0.0, 0.001]),
            Some([0, 1, 0, 1])
        );
    }
}
