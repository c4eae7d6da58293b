//! `patchtrace bench --scaling`: the methods, and with `--embree` embree-ref, on k×k grids
//! of the tea set.

use std::path::Path;

use anyhow::Context as _;
use glam::{DAffine3, DVec3};
use patchtrace_patch::{Aabb, BezierPatch};
use patchtrace_render::{Accel, Camera, Method, Object, RenderOptions, Scene};
use rayon::ThreadPool;

use super::embree::{EmbreeEstimate, EmbreeRef, PACKETS};
use super::measure::measure;
use super::report::{ScalingEmbreeRow, ScalingReport, ScalingRow, machine};
use super::scenes::{TEA_SET_SCENE, embedded_scene};
use super::table::scaling_table;
use super::{pool, render_options, unique, write_json};
use crate::cli::BenchArgs;

/// Grid sizes of `--scaling` (those up to `--max-grid`, then `--max-grid` itself).
const GRID_SIZES: [u32; 5] = [1, 2, 4, 8, 12];

/// The tessellation method is left out of a `--scaling` step above this many triangles: at
/// 96 B of triangle data plus ~40 B of BVH per triangle that is ~4.5 GB.
const MAX_SCALING_TRIANGLES: u64 = 1 << 25;

/// The grid sizes of `--scaling` up to `max`, ending at `max`.
fn grid_sizes(max: u32) -> Vec<u32> {
    let mut sizes: Vec<u32> = GRID_SIZES.into_iter().filter(|&k| k < max).collect();
    sizes.push(max);
    sizes
}

/// A camera that sees the whole box `bounds` from the front (−y), 50° above the horizontal,
/// as close as keeps the box's corners within 95 % of the film's half-width and half-height.
///
/// With the eye at distance d from the box centre along the unit vector `back`, a corner at
/// offset r from the centre lies at depth d − r·back and projects to
/// (r·right) / ((d − r·back) · tan(fov/2) · W/H) across and (r·up) / ((d − r·back) · tan(fov/2))
/// up the film (in half-sizes), so it is in view from d ≥ r·back + |r·right| / (fill · tan ·
/// W/H) and d ≥ r·back + |r·up| / (fill · tan) on: the distance is the largest of these.
fn overview_camera(bounds: Aabb, width: u32, height: u32) -> Option<Camera> {
    const FOV: f64 = 35.0;
    const FILL: f64 = 0.95;
    let elevation = 50f64.to_radians();
    let back = DVec3::new(0.0, -elevation.cos(), elevation.sin());
    // The camera's frame, as `Camera::new` builds it from forward = −back and up = z.
    let right = (-back).cross(DVec3::Z).normalize();
    let up = right.cross(-back);
    let tan_half = (0.5 * FOV).to_radians().tan();
    let aspect = f64::from(width) / f64::from(height);
    let centre = bounds.center();
    let mut distance: f64 = 0.0;
    for k in 0..8 {
        let pick = |bit: u32, lo: f64, hi: f64| if k & bit == 0 { lo } else { hi };
        let corner = DVec3::new(
            pick(1, bounds.min.x, bounds.max.x),
            pick(2, bounds.min.y, bounds.max.y),
            pick(4, bounds.min.z, bounds.max.z),
        );
        let r = corner - centre;
        distance = distance
            .max(r.dot(back) + r.dot(right).abs() / (FILL * tan_half * aspect))
            .max(r.dot(back) + r.dot(up).abs() / (FILL * tan_half));
    }
    Camera::new(
        centre + distance.max(f64::MIN_POSITIVE) * back,
        centre,
        DVec3::Z,
        FOV,
        width,
        height,
    )
}

/// `tea_set` copied k×k times on a grid in the xy-plane (cells 1.2× the set's extent, so
/// that copies do not touch), framed by [`overview_camera`].
fn tea_set_grid(
    base: &Scene,
    tea_set: &[Object],
    k: u32,
    width: u32,
    height: u32,
) -> anyhow::Result<Scene> {
    let set_bounds = tea_set
        .iter()
        .flat_map(|o| &o.patches)
        .fold(Aabb::EMPTY, |b, p| b.union(p.bounds()));
    let cell = 1.2 * (set_bounds.max - set_bounds.min);
    let mut objects = Vec::new();
    let mut bounds = Aabb::EMPTY;
    for i in 0..k {
        for j in 0..k {
            let offset = DVec3::new(f64::from(i) * cell.x, f64::from(j) * cell.y, 0.0);
            let shift = DAffine3::from_translation(offset);
            for object in tea_set {
                let patches: Vec<BezierPatch> = object
                    .patches
                    .iter()
                    .map(|p| p.transformed(&shift))
                    .collect();
                for p in &patches {
                    bounds = bounds.union(p.bounds());
                }
                objects.push(Object {
                    patches,
                    ..object.clone()
                });
            }
        }
    }
    let camera = overview_camera(bounds, width, height).context("cannot frame the tea-set grid")?;
    Ok(Scene {
        camera,
        objects,
        bounds,
        ..base.clone()
    })
}

/// `patchtrace bench --scaling`, at the largest of `threads`.
pub fn run(args: &BenchArgs, threads: &[u32]) -> anyhow::Result<()> {
    let t = *threads.last().expect("at least one thread count");
    let (width, height) = args.size.size((1024, 768), false);
    patchtrace_render::scene::check_film_limits(width, height, args.spp)
        .map_err(anyhow::Error::msg)?;
    let methods = if args.methods.is_empty() {
        vec![Method::default()]
    } else {
        unique(&args.methods)
    };
    let base = embedded_scene(TEA_SET_SCENE, "teaset")?;
    let tea_set = tea_set_objects(&base);
    let patches_per_set: usize = tea_set.iter().map(|o| o.patches.len()).sum();
    let render_options = render_options(args);
    let machine = machine();
    let pool = pool(t)?;
    let mut report = ScalingReport {
        machine,
        width,
        height,
        spp: args.spp,
        integrator: render_options.integrator.name().into(),
        repeat: args.repeat,
        threads: t,
        tolerance: args.accel.tolerance(),
        tess_grid: args.accel.tess_grid(),
        tess_tolerance: args.accel.tess_tolerance,
        patches_per_set,
        rows: Vec::new(),
        embree: Vec::new(),
        skipped: Vec::new(),
    };
    for k in grid_sizes(args.max_grid) {
        let scene = tea_set_grid(&base, &tea_set, k, width, height)?;
        let grid = Grid { k, scene: &scene };
        for &method in &methods {
            measure_on_grid(args, &pool, &grid, method, &render_options, &mut report);
        }
        if let Some(binary) = &args.embree {
            embree_on_grid(args, binary, t, &grid, &mut report)?;
        }
    }
    print!("{}", scaling_table(&report));
    if let Some(path) = &args.json {
        write_json(path, &report)?;
    }
    Ok(())
}

/// One step of `--scaling`: k×k tea sets.
struct Grid<'a> {
    k: u32,
    scene: &'a Scene,
}

/// Measures `method` on `grid` and adds its row to `report`, or, for a tessellation of more
/// than [`MAX_SCALING_TRIANGLES`] or a method whose estimated memory is over the budget, why
/// it is skipped.
fn measure_on_grid(
    args: &BenchArgs,
    pool: &ThreadPool,
    grid: &Grid,
    method: Method,
    render_options: &RenderOptions,
    report: &mut ScalingReport,
) {
    let k = grid.k;
    let patches: usize = grid.scene.objects.iter().map(|o| o.patches.len()).sum();
    let options = args.accel.options(method);
    let estimate = Accel::estimate(&grid.scene.objects, &options);
    let triangles = estimate.primitives as u64;
    if method == Method::Tessellation && triangles > MAX_SCALING_TRIANGLES {
        report.skipped.push(format!(
            "{} on {k}x{k}: {triangles} triangles, more than {MAX_SCALING_TRIANGLES}",
            method.name()
        ));
        return;
    }
    if let Err(refusal) = args
        .accel
        .budget(grid.scene.max_memory)
        .check(method.name(), &estimate)
    {
        report
            .skipped
            .push(format!("{} on {k}x{k}: {refusal}", method.name()));
        return;
    }
    let m = measure(pool, grid.scene, &options, render_options, args.repeat);
    if !args.quiet {
        eprintln!(
            "patchtrace bench: {k}x{k} tea sets ({patches} patches), {}: build {:.3} s, best render {:.3} s",
            method.name(),
            m.build.as_secs_f64(),
            m.best().as_secs_f64()
        );
    }
    report.rows.push(ScalingRow {
        grid: k,
        copies: k * k,
        patches,
        method: method.name().into(),
        build_seconds: m.build.as_secs_f64(),
        render_seconds_best: m.best().as_secs_f64(),
        build_plus_render_seconds: (m.build + m.best()).as_secs_f64(),
        mrays_per_second_best: m.mrays_per_second(m.best()),
        mrays_per_second_median: m.mrays_per_second(m.median()),
        rays: m.counters.rays.total(),
        hits: m.hits,
        work_per_ray: m.work_per_ray(),
        geometry_bytes: m.geometry_bytes,
        bvh_bytes: m.bvh_bytes,
    });
}

/// Runs embree-ref with each packet size on `grid`, the whole grid written in world space as
/// one `.bpt` and traced from the grid's camera at `threads` threads, and adds its rows to
/// `report`; or, where its estimated memory is over the budget, adds rows that say it was
/// skipped and why, without writing the model. A failing embree-ref is an error: the peer
/// was asked for.
fn embree_on_grid(
    args: &BenchArgs,
    binary: &Path,
    threads: u32,
    grid: &Grid,
    report: &mut ScalingReport,
) -> anyhow::Result<()> {
    let k = grid.k;
    let patches: usize = grid.scene.objects.iter().map(|o| o.patches.len()).sum();
    let estimate = EmbreeEstimate::new(patches, args.accel.tess_grid());
    let row = |packet: u32| ScalingEmbreeRow {
        grid: k,
        copies: k * k,
        patches,
        packet,
        triangles: estimate.triangles,
        estimated_bytes: estimate.peak_bytes,
        skipped: None,
        build_seconds: None,
        render_seconds_best: None,
        build_plus_render_seconds: None,
        mrays_per_second_best: None,
        geometry_bytes: None,
        hits: None,
    };
    let budget = args.accel.budget(grid.scene.max_memory);
    if let Some(refusal) = estimate.refusal(&budget) {
        report
            .skipped
            .push(format!("embree-ref on {k}x{k}: {refusal}"));
        for packet in PACKETS {
            report.embree.push(ScalingEmbreeRow {
                skipped: Some(refusal.clone()),
                ..row(packet)
            });
        }
        return Ok(());
    }
    let embree = EmbreeRef::prepare(binary, grid.scene, args.accel.tess_grid())?;
    for packet in PACKETS {
        let e = embree.run(threads, args.repeat, packet)?;
        if !args.quiet {
            eprintln!(
                "patchtrace bench: {k}x{k} tea sets ({patches} patches), embree-ref --packet \
                 {packet}: build {} s, best pass {:.3} s",
                e.build_seconds.map_or("?".into(), |b| format!("{b:.3}")),
                e.trace_seconds
            );
        }
        report.embree.push(ScalingEmbreeRow {
            build_seconds: e.build_seconds,
            render_seconds_best: Some(e.trace_seconds),
            build_plus_render_seconds: e.build_seconds.map(|b| b + e.trace_seconds),
            mrays_per_second_best: Some(e.mrays_per_second),
            geometry_bytes: e.geometry_bytes,
            hits: e.hits,
            ..row(packet)
        });
    }
    Ok(())
}

/// The tea set's objects without its ground, which the grids leave out (the scene's
/// objects come first, then its ground: see `Scene::objects`).
fn tea_set_objects(base: &Scene) -> Vec<Object> {
    base.objects
        .iter()
        .filter(|o| o.name != "ground")
        .cloned()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::embree::write_world_bpt;
    use super::*;

    #[test]
    fn grid_sizes_end_at_the_maximum() {
        assert_eq!(grid_sizes(12), [1, 2, 4, 8, 12]);
        assert_eq!(grid_sizes(3), [1, 2, 3]);
        assert_eq!(grid_sizes(1), [1]);
        assert_eq!(grid_sizes(16), [1, 2, 4, 8, 12, 16]);
    }

    /// The 2×2 grid embree-ref is given reads back as the scaling scene's world-space
    /// patches: as many, in the same order, every coordinate bit for bit.
    #[test]
    fn the_grid_embree_ref_reads_is_the_scaling_scene() {
        let base = embedded_scene(TEA_SET_SCENE, "teaset-grid-test").unwrap();
        let tea_set = tea_set_objects(&base);
        let scene = tea_set_grid(&base, &tea_set, 2, 64, 48).unwrap();
        let expected: Vec<BezierPatch> = scene
            .objects
            .iter()
            .flat_map(|o| o.patches.iter().cloned())
            .collect();
        assert_eq!(expected.len(), 4 * 74);
        // The copies are shifted apart: the grid is not four times the same set.
        assert_ne!(expected[0], expected[74]);

        let dir = super::super::scenes::TempDir::new("grid-bpt-test").unwrap();
        let path = dir.0.join("grid.bpt");
        assert_eq!(write_world_bpt(&scene, &path).unwrap(), expected.len());
        let read = patchtrace_patch::read_bpt(&path).unwrap();
        assert_eq!(read.len(), expected.len());
        for (i, (a, b)) in read.iter().zip(&expected).enumerate() {
            assert_eq!(a, b, "patch {i}");
        }
    }
}
