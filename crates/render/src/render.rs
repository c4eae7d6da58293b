//! The render loop: the image is cut into 16×16 tiles rendered in parallel by rayon, each
//! into its own pixels of the film; every pixel's samples depend only on (pixel, sample,
//! seed) and the counters are integer sums, so the image and the statistics are
//! bit-identical for any number of threads.

use std::fmt;
use std::sync::Arc;

use glam::{DVec2, DVec3};
use patchtrace_patch::{Ray, Work, all_finite};
use rayon::prelude::*;

use crate::accel::{Accel, SurfaceHit};
use crate::camera::{Camera, Footprint};
use crate::film::{Aov, Film};
use crate::integrator::{Context, IntegratorKind, heat_color};
use crate::material::Color;
use crate::phases::{Clock, Merge, NoClock, Phase, PhaseTimer, PhaseTimes};
use crate::sampler::{Sampler, r2_point};
use crate::scene::Scene;
use crate::stats::RenderCounters;

/// Side of the square tiles the image is rendered in, in pixels, counted from the top left
/// of the rendered window.
pub const TILE: u32 = 16;

/// One-sample renders trace their camera rays in packets of PACKET_WIDTH × PACKET_HEIGHT
/// pixels ([`Accel::intersect_packet`]). Callgrind, render loop, 1024×768 bench view,
/// instructions per camera ray at 4×4 / 8×4 / 8×8 pixels: tessellation 703 / 674 / 706,
/// subdivision 1 378 / 1 352 / 1 374, clipping 1 716 / 1 689 / 1 719 (8×8 with 64-bit ray
/// masks, which cost 8×4 +72).
const PACKET_WIDTH: usize = 8;
/// Rows of pixels in one packet of camera rays (and so in one band of
/// [`render_into`]'s blocks).
pub const PACKET_HEIGHT: usize = 4;
const PACKET: usize = PACKET_WIDTH * PACKET_HEIGHT;
const _: () = assert!(
    (TILE as usize).is_multiple_of(PACKET_WIDTH) && (TILE as usize).is_multiple_of(PACKET_HEIGHT)
);

/// The fewest tiles of a band one rayon task renders. With one tile per task, stealing the
/// culled tiles (~14 instructions per pixel) cost more than they hold: the bench view's
/// tessellation at 2 threads ran 1.83–1.88× its 1-thread speed, against 1.88–2.02× with 16
/// and 1.99–2.07× with whole bands (64 tiles at 1024 pixels; `patchtrace bench`, best of
/// 9–15, alternating). A quarter band keeps the tail of a long shaded render short.
const TILES_PER_TASK: usize = 16;

/// Told how a render advances, tile by tile: [`render_into`] calls [`Progress::start`] once
/// with the number of tiles, [`Progress::tile_done`] from the worker threads as each tile is
/// finished (once per tile, never per ray), and [`Progress::finish`] once all are done.
pub trait Progress: Send + Sync + fmt::Debug {
    /// The render is about to render `tiles` tiles.
    fn start(&self, tiles: u64);
    /// One more tile is rendered.
    fn tile_done(&self);
    /// Every tile is rendered.
    fn finish(&self);
}

/// What to render, beyond the scene.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// How each sample's radiance (or AOV colour) is computed.
    pub integrator: IntegratorKind,
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of the samplers: equal seeds give equal images.
    pub seed: u64,
    /// Pixel window `[x0, x1) × [y0, y1)` of the full image (see [`crop_window`]).
    pub window: Option<[u32; 4]>,
    /// Fill every AOV from a pixel-centre ray (traced in addition to the samples when
    /// spp > 1). Without it only `cost` is filled (and, for spp = 1, everything).
    pub aovs: bool,
    /// Told of the render's progress; `None` costs nothing per tile.
    pub progress: Option<Arc<dyn Progress>>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            integrator: IntegratorKind::Shaded,
            spp: 1,
            seed: 0,
            window: None,
            aovs: false,
            progress: None,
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

/// Traces the rays through the pixel centres of rows `rows` of `camera`'s image (the
/// renderer's one-sample rays) in the renderer's packets: blocks of PACKET_WIDTH ×
/// [`PACKET_HEIGHT`] pixels from the top left of the rows, clipped to the image, which are
/// the renderer's blocks where `rows` starts at a multiple of [`PACKET_HEIGHT`]. Calls
/// `found(x, y, hit, work)` for every pixel, block by block. For callers that measure the
/// camera rays alone (`patchtrace compare`) and the tests that check the render loop.
pub fn trace_pixel_centres(
    accel: &Accel,
    camera: &Camera,
    rows: std::ops::Range<u32>,
    mut found: impl FnMut(u32, u32, &Ray, Option<&SurfaceHit>, &Work),
) {
    let (w, h) = (PACKET_WIDTH as u32, PACKET_HEIGHT as u32);
    let rows = rows.start..rows.end.min(camera.height);
    for by in rows.clone().step_by(PACKET_HEIGHT) {
        for bx in (0..camera.width).step_by(PACKET_WIDTH) {
            let mut pixels = [(0, 0); PACKET];
            let mut n = 0;
            for y in by..(by + h).min(rows.end) {
                for x in bx..(bx + w).min(camera.width) {
                    pixels[n] = (x, y);
                    n += 1;
                }
            }
            let rays: [Ray; PACKET] =
                std::array::from_fn(|k| camera.ray(pixels[k].0, pixels[k].1, DVec2::splat(0.5)));
            accel.intersect_packet(&rays[..n], |k, hit, work| {
                let (x, y) = pixels[k];
                found(x, y, &rays[k], hit, work);
            });
        }
    }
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
    render_tiles::<NoClock>(scene, accel, options, film).0
}

/// [`render`], also timing the render loop's phases ([`crate::phases`]): the same image and
/// counters, bit for bit, for a few clock reads per packet of camera rays.
pub fn render_timed(
    scene: &Scene,
    accel: &Accel,
    options: &RenderOptions,
) -> (Film, RenderCounters, PhaseTimes) {
    let mut film = new_film(scene, options);
    let (counters, times) = render_tiles::<PhaseTimer>(scene, accel, options, &mut film);
    (film, counters, times)
}

/// [`render_into`] with the clock `C`, whose tiles' times are summed.
fn render_tiles<C: Clock>(
    scene: &Scene,
    accel: &Accel,
    options: &RenderOptions,
    film: &mut Film,
) -> (RenderCounters, C::Times) {
    let camera = &scene.camera;
    let [wx0, wx1, wy0, wy1] = window(scene, options);
    assert!(
        (film.x0, film.y0, film.width, film.height) == (wx0, wy0, wx1 - wx0, wy1 - wy0),
        "render_into: the film does not match the scene's window"
    );

    let ctx = Context::for_scene(scene, accel, options.integrator);
    let calibration = C::calibrate();

    let tile_count = (wx1 - wx0).div_ceil(TILE) as u64 * (wy1 - wy0).div_ceil(TILE) as u64;
    let progress = options.progress.as_deref();
    if let Some(progress) = progress {
        progress.start(tile_count);
    }
    let exposure = scene.exposure.exp2();
    let footprints: Vec<Footprint> = accel
        .top_boxes()
        .iter()
        .map(|b| camera.footprint(b))
        .collect();
    // Bands of TILE rows are contiguous in the film: each band's tiles render in parallel,
    // each straight into its own column range of the band's rows, so no thread waits on a
    // serial assembly of the image (which took 10–20 ms of a 100 ms render at 1024×768).
    let width = (wx1 - wx0) as usize;
    let band_len = width * TILE as usize;
    let band_counters: Vec<(RenderCounters, C::Times)> = film
        .color
        .par_chunks_mut(band_len)
        .zip(film.aov.par_chunks_mut(band_len))
        .enumerate()
        .map(|(band, (colors, aovs))| {
            let ty = wy0 + band as u32 * TILE;
            let rows = colors.len() / width;
            let (mut colors, mut aovs) = (tile_parts(colors, width), tile_parts(aovs, width));
            colors
                .par_chunks_mut(rows)
                .zip(aovs.par_chunks_mut(rows))
                .enumerate()
                .with_min_len(TILES_PER_TASK)
                .map(|(column, (colors, aovs))| {
                    let tx = wx0 + column as u32 * TILE;
                    let tile = [tx, (tx + TILE).min(wx1), ty, (ty + TILE).min(wy1)];
                    let mut pixels = TilePixels { colors, aovs };
                    let c = render_tile(
                        &ctx,
                        options,
                        tile,
                        &footprints,
                        exposure,
                        &mut pixels,
                        C::new(calibration),
                    );
                    if let Some(progress) = progress {
                        progress.tile_done();
                    }
                    c
                })
                .reduce(Default::default, |mut a, b| {
                    a.0 += b.0;
                    a.1.merge(b.1);
                    a
                })
        })
        .collect();
    if let Some(progress) = progress {
        progress.finish();
    }
    let mut counters = RenderCounters::default();
    let mut times = C::Times::default();
    for (c, t) in band_counters {
        counters += c;
        times.merge(t);
    }
    if options.integrator == IntegratorKind::Cost {
        colour_cost(film);
    }
    (counters, times)
}

/// A band of `width`-pixel rows cut into its tiles' TILE-wide parts of rows, tile by tile:
/// with n rows, tile i's rows are elements n·i … n·i + n − 1. The band's tiles can write
/// their parts in parallel.
fn tile_parts<T>(band: &mut [T], width: usize) -> Vec<&mut [T]> {
    let mut rows: Vec<_> = band
        .chunks_mut(width)
        .map(|row| row.chunks_mut(TILE as usize))
        .collect();
    let tiles = width.div_ceil(TILE as usize);
    let mut parts = Vec::with_capacity(tiles * rows.len());
    for _ in 0..tiles {
        parts.extend(rows.iter_mut().filter_map(Iterator::next));
    }
    parts
}

/// A tile's pixels in the film: row r of the tile is `colors[r]`, `aovs[r]`.
struct TilePixels<'a, 'b> {
    colors: &'a mut [&'b mut [Color]],
    aovs: &'a mut [&'b mut [Aov]],
}

impl TilePixels<'_, '_> {
    /// Sets every pixel to `pixel(column, row)`, in tile coordinates (both < TILE, which
    /// the zips with `0..TILE` tell the compiler: no bounds checks on per-column arrays).
    #[inline]
    fn fill_with(&mut self, mut pixel: impl FnMut(usize, usize) -> (Color, Aov)) {
        let rows = self.colors.iter_mut().zip(self.aovs.iter_mut());
        for ((colors, aovs), row) in rows.zip(0..TILE as usize) {
            for ((c, a), column) in colors.iter_mut().zip(aovs.iter_mut()).zip(0..TILE as usize) {
                (*c, *a) = pixel(column, row);
            }
        }
    }
}

impl TilePixels<'_, '_> {
    /// The tile's blocks of up to [`PACKET`] pixels, PACKET_WIDTH × PACKET_HEIGHT from the
    /// top left: pixel k of a block `(at, n)` (k < n) is `at[k]` = (column, row), row by
    /// row.
    #[inline(always)]
    fn blocks(&self) -> impl Iterator<Item = ([(usize, usize); PACKET], usize)> + use<> {
        let height = self.colors.len();
        let width = self.colors.first().map_or(0, |r| r.len());
        let corners = (0..height)
            .step_by(PACKET_HEIGHT)
            .flat_map(move |by| (0..width).step_by(PACKET_WIDTH).map(move |bx| (bx, by)));
        corners.map(move |(bx, by)| {
            let mut at = [(0, 0); PACKET];
            let mut n = 0;
            for row in by..(by + PACKET_HEIGHT).min(height) {
                for column in bx..(bx + PACKET_WIDTH).min(width) {
                    at[n] = (column, row);
                    n += 1;
                }
            }
            (at, n)
        })
    }

    /// Sets pixel (column, row) of the tile.
    #[inline(always)]
    fn set(&mut self, (column, row): (usize, usize), (color, aov): (Color, Aov)) {
        (self.colors[row][column], self.aovs[row][column]) = (color, aov);
    }
}

/// Renders one tile into `pixels`: spp > 1 samples placed by the R₂ sequence, or one
/// sample through each pixel centre.
///
/// Camera rays of a tile outside the film footprints of all the BVH's top boxes
/// ([`Accel::top_boxes`], [`Camera::footprint`], computed once per render) miss all
/// geometry: they are resolved without a BVH query, with the same (empty) hit and work the
/// query would have given. A simple form of frustum culling for coherent camera rays
/// (Reshetov, Soupikov, Hurley, "Multi-level ray tracing algorithm", SIGGRAPH 2005). When
/// the integrator gives all misses one colour, such a tile's pixels are all its first
/// pixel's.
///
/// [`Camera::footprint`]: crate::camera::Camera::footprint
fn render_tile<C: Clock>(
    ctx: &Context,
    options: &RenderOptions,
    [x0, x1, y0, y1]: [u32; 4],
    footprints: &[Footprint],
    exposure: f64,
    pixels: &mut TilePixels,
    mut clock: C,
) -> (RenderCounters, C::Times) {
    clock.start();
    let rect = [x0, x1, y0, y1].map(f64::from);
    let may_hit = footprints.iter().any(|f| f.may_meet(rect));
    let camera_rays = if options.spp > 1 {
        options.spp + u32::from(options.aovs)
    } else {
        1
    };
    let mut counters = RenderCounters::default();
    counters.rays.camera = u64::from(camera_rays) * u64::from((x1 - x0) * (y1 - y0));
    if !may_hit {
        counters.rays.camera_culled = counters.rays.camera;
    }
    let tile = TileJob {
        ctx,
        options,
        origin: [x0, y0],
        // Exposure is a property of the shaded image, not of the debug views.
        scale: if ctx.kind == IntegratorKind::Shaded {
            exposure
        } else {
            1.0
        },
        camera_rays,
    };
    if may_hit {
        tile.render(pixels, &mut counters, ctx.accel, &mut clock);
    } else if ctx.kind.misses_are_uniform() {
        // Every pixel would compute what the first one does.
        let first = tile.render_one(&mut counters, &Culled, &mut clock);
        clock.lap(Phase::Other);
        pixels.fill_with(|_, _| first);
        clock.lap(Phase::Film);
    } else {
        tile.render(pixels, &mut counters, &Culled, &mut clock);
    }
    (counters, clock.finish())
}

/// What every pixel of a tile shares.
struct TileJob<'a> {
    ctx: &'a Context<'a>,
    options: &'a RenderOptions,
    /// The tile's top-left pixel.
    origin: [u32; 2],
    /// Of the pixels' mean colour.
    scale: f64,
    /// Per pixel.
    camera_rays: u32,
}

/// Intersection of camera rays: the accelerator's, or none for a culled tile (a separate
/// copy of the loop, without the test per ray).
trait Intersect {
    fn intersect(&self, ray: &Ray, work: &mut Work) -> Option<SurfaceHit>;
    /// `found(r, hit, work)` for each of up to [`PACKET`] rays, in order.
    fn intersect_packet(&self, rays: &[Ray], found: impl FnMut(usize, Option<&SurfaceHit>, &Work));
}

impl Intersect for Accel {
    #[inline(always)]
    fn intersect(&self, ray: &Ray, work: &mut Work) -> Option<SurfaceHit> {
        Accel::intersect(self, ray, work)
    }

    #[inline(always)]
    fn intersect_packet(&self, rays: &[Ray], found: impl FnMut(usize, Option<&SurfaceHit>, &Work)) {
        Accel::intersect_packet(self, rays, found);
    }
}

/// The camera rays of a culled tile: no hits, no work.
struct Culled;

impl Intersect for Culled {
    #[inline(always)]
    fn intersect(&self, _: &Ray, _: &mut Work) -> Option<SurfaceHit> {
        None
    }

    #[inline(always)]
    fn intersect_packet(
        &self,
        rays: &[Ray],
        mut found: impl FnMut(usize, Option<&SurfaceHit>, &Work),
    ) {
        for r in 0..rays.len() {
            found(r, None, &Work::default());
        }
    }
}

impl TileJob<'_> {
    /// Renders every pixel of the tile, block by block of up to [`PACKET`] pixels, whose
    /// camera rays are traced together (one packet per sample index).
    #[inline]
    fn render<C: Clock>(
        &self,
        pixels: &mut TilePixels,
        counters: &mut RenderCounters,
        intersect: &impl Intersect,
        clock: &mut C,
    ) {
        let blocks = pixels.blocks();
        if self.options.spp > 1 {
            for (at, n) in blocks {
                let at = &at[..n];
                self.jittered_block(at, counters, intersect, clock, |k, p| pixels.set(at[k], p));
            }
            return;
        }
        let [x0, y0] = self.origin;
        let camera = &self.ctx.scene.camera;
        // The centre rays' direction terms, once per column and row of the tile.
        let columns: [DVec3; TILE as usize] =
            std::array::from_fn(|i| camera.column_term(x0 + i as u32, 0.5));
        let rows: [DVec3; TILE as usize] =
            std::array::from_fn(|i| camera.row_term(y0 + i as u32, 0.5));
        // The rays share origin and interval: only their direction is per pixel.
        let mut rays = [Ray::new(camera.eye, camera.forward()); PACKET];
        for (at, n) in blocks {
            let at = &at[..n];
            clock.begin_packet();
            for (ray, &(column, row)) in rays.iter_mut().zip(at) {
                ray.dir = camera.direction_from_terms(columns[column], rows[row]);
            }
            intersect.intersect_packet(&rays[..n], |k, hit, work| {
                clock.lap(Phase::Camera);
                let (column, row) = at[k];
                let (x, y) = (x0 + column as u32, y0 + row as u32);
                let pixel = self.centre_pixel(x, y, &rays[k], hit, work, counters, clock);
                clock.lap(Phase::Shading);
                pixels.set(at[k], pixel);
                clock.lap(Phase::Film);
            });
            clock.end_packet();
        }
    }

    /// The tile's top-left pixel.
    fn render_one<C: Clock>(
        &self,
        counters: &mut RenderCounters,
        intersect: &impl Intersect,
        clock: &mut C,
    ) -> (Color, Aov) {
        let [x, y] = self.origin;
        if self.options.spp > 1 {
            let mut pixel = Default::default();
            self.jittered_block(&[(0, 0)], counters, intersect, clock, |_, p| pixel = p);
            pixel
        } else {
            clock.lap(Phase::Other);
            let ray = self.ctx.scene.camera.ray(x, y, DVec2::splat(0.5));
            let mut work = Work::default();
            let hit = intersect.intersect(&ray, &mut work);
            clock.lap(Phase::Camera);
            let pixel = self.centre_pixel(x, y, &ray, hit.as_ref(), &work, counters, clock);
            clock.lap(Phase::Shading);
            pixel
        }
    }

    /// One sample through the centre of pixel (x, y), whose ray `ray` found `hit` with
    /// `work`.
    #[inline(always)]
    fn centre_pixel<C: Clock>(
        &self,
        x: u32,
        y: u32,
        ray: &Ray,
        hit: Option<&SurfaceHit>,
        work: &Work,
        counters: &mut RenderCounters,
        clock: &mut C,
    ) -> (Color, Aov) {
        let mut aov = Aov::default();
        aov.record(hit);
        aov.cost = work.total() as f32;
        let mut sampler = Sampler::new(x, y, 0, self.options.seed);
        let c = self
            .ctx
            .sample_timed(ray, hit, work, &mut sampler, counters, clock);
        counters.work += *work;
        // A NaN or ∞ sample (never expected) must not poison the pixel.
        let mut sum = Color::ZERO;
        if all_finite([c]) {
            sum += c;
        }
        (sum * self.scale, aov)
    }

    /// spp samples of each pixel `at[k]` of a block (tile coordinates) placed by the R₂
    /// sequence, and its centre ray if the options ask for AOVs, the block's rays of each
    /// sample index in one packet; `write(k, pixel)` receives pixel k's colour and AOVs.
    /// Each pixel's samples are summed in their order, as they would be alone.
    #[inline]
    fn jittered_block<C: Clock>(
        &self,
        at: &[(usize, usize)],
        counters: &mut RenderCounters,
        intersect: &impl Intersect,
        clock: &mut C,
        mut write: impl FnMut(usize, (Color, Aov)),
    ) {
        let (camera, seed, spp) = (&self.ctx.scene.camera, self.options.seed, self.options.spp);
        let [x0, y0] = self.origin;
        let pixel = |k: usize| (x0 + at[k].0 as u32, y0 + at[k].1 as u32);
        let n = at.len();
        // A per-pixel toroidal shift of the R₂ sequence: low discrepancy within the pixel,
        // no correlation between pixels. Sample index u32::MAX is reserved for it.
        let mut shifts = [DVec2::ZERO; PACKET];
        for (k, shift) in shifts[..n].iter_mut().enumerate() {
            let (x, y) = pixel(k);
            *shift = Sampler::new(x, y, u32::MAX, seed).next_2d();
        }
        let mut sums = [Color::ZERO; PACKET];
        let mut works = [Work::default(); PACKET];
        let mut rays = [Ray::new(camera.eye, camera.forward()); PACKET];
        for s in 0..spp {
            clock.begin_packet();
            for (k, ray) in rays[..n].iter_mut().enumerate() {
                let (x, y) = pixel(k);
                *ray = camera.ray(x, y, r2_point(s, shifts[k]));
            }
            intersect.intersect_packet(&rays[..n], |k, hit, work| {
                clock.lap(Phase::Camera);
                let (x, y) = pixel(k);
                let mut sampler = Sampler::new(x, y, s, seed);
                works[k] += *work;
                let c = self
                    .ctx
                    .sample_timed(&rays[k], hit, work, &mut sampler, counters, clock);
                if all_finite([c]) {
                    sums[k] += c;
                }
                clock.lap(Phase::Shading);
            });
            clock.end_packet();
        }
        let mut aovs = [Aov::default(); PACKET];
        if self.options.aovs {
            clock.begin_packet();
            for (k, ray) in rays[..n].iter_mut().enumerate() {
                let (x, y) = pixel(k);
                *ray = camera.ray(x, y, DVec2::splat(0.5));
            }
            intersect.intersect_packet(&rays[..n], |k, hit, work| {
                clock.lap(Phase::Camera);
                aovs[k].record(hit);
                works[k] += *work;
                clock.lap(Phase::Film);
            });
            clock.end_packet();
        }
        clock.lap(Phase::Other);
        for k in 0..n {
            counters.work += works[k];
            aovs[k].cost = works[k].total() as f32 / self.camera_rays as f32;
            write(k, (sums[k] / f64::from(spp) * self.scale, aovs[k]));
        }
        clock.lap(Phase::Film);
    }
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
    use crate::accel::{AccelOptions, Method};

    /// Every pixel of a one-sample render is what its centre ray gives when traced in the
    /// packet of its block of pixels (`Accel::intersect_packet`, whose hits are those of
    /// single rays: see its tests) and shaded by the integrator: the tile loop's per-column
    /// and per-row ray terms, its blocks, its culled tiles (filled from one pixel where
    /// misses are uniform) and its writes into partial tiles (72×40) change no bit. All
    /// methods; the debug views, AO and the path tracer (whose culled misses see the sky per
    /// pixel).
    #[test]
    fn one_sample_pixels_are_their_centre_rays() {
        let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
        let text = r#"
[camera]
eye = [0.0, -9.0, 4.0]
look_at = [0.2, 0.0, 1.4]
fov = 35.0
[film]
width = 72
height = 40
spp = 1
[ground]
enabled = false
[[object]]
model = "teapot.bpt"
material = "porcelain"
"#;
        let scene = Scene::from_str_in(text, "test.toml", &assets).unwrap();
        let camera = &scene.camera;
        for method in Method::ALL {
            let accel_options = AccelOptions {
                method,
                ..AccelOptions::default()
            };
            let accel = Accel::build(&scene.objects, &accel_options, 9.0);
            for kind in [
                IntegratorKind::Depth,
                IntegratorKind::Normals,
                IntegratorKind::Id,
                IntegratorKind::Ao,
                IntegratorKind::Shaded,
            ] {
                let options = RenderOptions {
                    integrator: kind,
                    seed: 5,
                    ..RenderOptions::default()
                };
                let (film, counters) = render(&scene, &accel, &options);
                let culled = counters.rays.camera_culled;
                assert!(
                    culled > 0 && culled < counters.rays.camera,
                    "{culled} culled"
                );
                let ctx = Context::for_scene(&scene, &accel, kind);
                let scale = if kind == IntegratorKind::Shaded {
                    scene.exposure.exp2()
                } else {
                    1.0
                };
                // The packets of `trace_pixel_centres`, built apart from the render loop's.
                trace_pixel_centres(&accel, camera, 0..camera.height, |x, y, ray, hit, work| {
                    let mut aov = Aov::default();
                    aov.record(hit);
                    aov.cost = work.total() as f32;
                    let sampler = &mut Sampler::new(x, y, 0, options.seed);
                    let mut ignored = RenderCounters::default();
                    let c = ctx.sample(ray, hit, work, sampler, &mut ignored);
                    assert!(c.is_finite());
                    let i = film.index(x, y);
                    let bits = |c: Color| c.to_array().map(f64::to_bits);
                    let expected = (Color::ZERO + c) * scale;
                    let at = format!("{method:?} {kind:?} ({x}, {y})");
                    assert_eq!(bits(film.color[i]), bits(expected), "{at}");
                    assert_eq!(film.aov[i], aov, "{at}");
                });
            }
        }
    }

    /// A timed render is the untimed one, bit for bit (film, AOVs and counters), for the
    /// path tracer with AOVs and for a one-sample view, at 1 and 2 threads; its phases are
    /// non-negative, sum to the tiles' total and give camera rays time.
    #[test]
    fn timing_changes_nothing() {
        let scene = Scene::embedded_default().unwrap();
        let mut scene = scene;
        (scene.camera.width, scene.camera.height) = (40, 24);
        let accel = Accel::for_scene(&scene, &AccelOptions::default());
        for (integrator, spp, aovs) in [
            (IntegratorKind::Shaded, 3, true),
            (IntegratorKind::Ao, 1, false),
        ] {
            let options = RenderOptions {
                integrator,
                spp,
                aovs,
                seed: 3,
                ..RenderOptions::default()
            };
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let (film, counters) = pool.install(|| render(&scene, &accel, &options));
                let (timed, timed_counters, times) =
                    pool.install(|| render_timed(&scene, &accel, &options));
                let bits = |f: &Film| -> Vec<[u64; 3]> {
                    f.color
                        .iter()
                        .map(|c| c.to_array().map(f64::to_bits))
                        .collect()
                };
                assert_eq!(bits(&film), bits(&timed), "{integrator:?} {threads}");
                assert_eq!(film.aov, timed.aov, "{integrator:?} {threads}");
                assert_eq!(counters, timed_counters, "{integrator:?} {threads}");
                let phases = Phase::ALL.map(|p| times.seconds(p));
                assert!(phases.iter().all(|&s| s >= 0.0), "{phases:?}");
                let sum: f64 = phases.iter().sum();
                // Each phase is a ratio of nanosecond sums: equal to the total up to the
                // rounding of six f64 products (relative 1e-12 is ~10⁴ times that).
                assert!((sum - times.total_seconds()).abs() <= 1e-12 * sum.max(1.0));
                assert!(times.seconds(Phase::Camera) > 0.0, "{times:?}");
                let (timed_packets, packets) = times.packets();
                assert!(timed_packets > 0 && timed_packets < packets, "{times:?}");
            }
        }
    }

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
