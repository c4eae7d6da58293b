//! `patchtrace bench`'s reports as aligned text tables.

use super::report::{Machine, Report, ScalingReport, WorkPerRay};
use super::{threads_text, unique};
use crate::cli::shared::tessellation_text;

/// Rows as columns padded to their widest cell: the first left-aligned, the rest
/// right-aligned. Cells hold no spaces, so every row splits back into its cells.
fn aligned(rows: &[Vec<String>]) -> String {
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..columns)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in rows {
        let mut line = String::new();
        for (c, cell) in row.iter().enumerate() {
            let pad = " ".repeat(widths[c] - cell.chars().count());
            if c == 0 {
                line += cell;
                line += &pad;
            } else {
                line += "  ";
                line += &pad;
                line += cell;
            }
        }
        out += line.trim_end();
        out.push('\n');
    }
    out
}

fn cells(values: &[&str]) -> Vec<String> {
    values.iter().map(|s| s.to_string()).collect()
}

fn fixed(x: f64, digits: usize) -> String {
    format!("{x:.digits$}")
}

fn optional(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".into(), |x| fixed(x, digits))
}

fn kib(bytes: usize) -> String {
    fixed(bytes as f64 / 1024.0, 1)
}

fn machine_line(m: &Machine) -> String {
    let load = m.load_average.map_or("unknown".into(), |l| {
        format!("{:.2} {:.2} {:.2}", l[0], l[1], l[2])
    });
    format!(
        "machine: {}, {} logical cores; load average {load} at the start\n",
        m.cpu.as_deref().unwrap_or("unknown CPU"),
        m.logical_cores
    )
}

fn work_cells(w: &WorkPerRay) -> Vec<String> {
    [
        w.nodes_visited,
        w.patches_split,
        w.clip_iterations,
        w.newton_iterations,
        w.triangles_tested,
        w.total,
    ]
    .iter()
    .map(|&x| fixed(x, 2))
    .collect()
}

const WORK_HEADERS: [&str; 6] = [
    "nodes/ray",
    "split/ray",
    "clip/ray",
    "newton/ray",
    "triangles/ray",
    "work/ray",
];

/// The bench's report: speeds, then work and memory per method.
pub fn bench_table(report: &Report) -> String {
    let mut out = format!(
        "patchtrace bench: {} ({} patches) at {}x{}, {} spp, {} integrator; best and median of \
         {} renders per method and thread count; tolerance {:e}, {}\n",
        report.scene,
        report.patches,
        report.width,
        report.height,
        report.spp,
        report.integrator,
        report.repeat,
        report.tolerance,
        tessellation_text(report.tess_grid, report.tess_tolerance),
    );
    out += &machine_line(&report.machine);
    if !report.embree.is_empty() {
        out += &format!(
            "embree-ref: the same {} patches in world space, tessellated {}x{}, same camera; its \
             best of {} passes; embree-ref-1 traces single rays (rtcIntersect1), embree-ref-8 \
             packets of 8 (rtcIntersect8, 4x2 pixels)\n",
            report.patches, report.tess_grid, report.tess_grid, report.repeat
        );
    }
    out.push('\n');
    let fewest = report.runs.iter().map(|r| r.threads).min().unwrap_or(1);
    out += &speed_table(report, fewest);
    out.push('\n');
    out += &work_table(report, fewest);
    out
}

/// Per thread count, embree-ref's and every method's times and speeds.
fn speed_table(report: &Report, fewest: u32) -> String {
    let mut rows = vec![cells(&[
        "method",
        "threads",
        "build[s]",
        "best[s]",
        "median[s]",
        "Mrays/s",
        "median-Mrays/s",
        "vs-embree-1",
        "vs-embree-8",
        "speed-up",
        "hits",
    ])];
    let threads = unique(&report.runs.iter().map(|r| r.threads).collect::<Vec<_>>());
    for t in threads {
        for e in report.embree.iter().filter(|e| e.threads == t) {
            rows.push(vec![
                format!("embree-ref-{}", e.packet),
                match e.reported_threads {
                    Some(r) if r != t => format!("{t}({r})"),
                    _ => t.to_string(),
                },
                optional(e.build_seconds, 3),
                fixed(e.trace_seconds, 4),
                "-".into(),
                fixed(e.mrays_per_second, 2),
                "-".into(),
                optional(e.ratio_to_embree_packet1, 2),
                optional(e.ratio_to_embree_packet8, 2),
                optional(e.speedup, 2),
                e.hits.map_or("-".into(), |h| h.to_string()),
            ]);
        }
        for r in report.runs.iter().filter(|r| r.threads == t) {
            rows.push(vec![
                r.method.clone(),
                t.to_string(),
                fixed(r.build_seconds, 3),
                fixed(r.render_seconds_best, 4),
                fixed(r.render_seconds_median, 4),
                fixed(r.mrays_per_second_best, 2),
                fixed(r.mrays_per_second_median, 2),
                optional(r.ratio_to_embree_packet1, 2),
                optional(r.ratio_to_embree_packet8, 2),
                optional(r.speedup, 2),
                r.hits.map_or("-".into(), |h| h.to_string()),
            ]);
        }
    }
    let mut out = aligned(&rows);
    out += &format!(
        "(Mrays/s of the best render; vs-embree-1, vs-embree-8: over embree-ref's Mrays/s with \
         single rays, with packets of 8, at the same thread count; speed-up: over the same \
         method's at {fewest} thread{})\n",
        if fewest == 1 { "" } else { "s" }
    );
    if let Some(warning) = view_mismatch(report) {
        out += &warning;
    }
    out
}

/// Per method, the work per ray and the memory, which do not depend on the thread count
/// (taken at the `fewest` threads measured).
fn work_table(report: &Report, fewest: u32) -> String {
    let mut headers = vec!["method", "rays"];
    headers.extend(WORK_HEADERS);
    headers.extend([
        "cap-hits",
        "primitives",
        "geometry[KiB]",
        "BVH[KiB]",
        "total[KiB]",
    ]);
    let mut rows = vec![cells(&headers)];
    if let Some(e) = report.embree.first() {
        let mut row = vec!["embree-ref".to_string(), "-".into()];
        row.extend(std::iter::repeat_n("-".to_string(), WORK_HEADERS.len() + 1));
        row.push(e.triangles.map_or("-".into(), |t| t.to_string()));
        row.push(e.geometry_bytes.map_or("-".into(), |b| kib(b as usize)));
        row.extend(["-".into(), "-".into()]);
        rows.push(row);
    }
    for r in report.runs.iter().filter(|r| r.threads == fewest) {
        let mut row = vec![r.method.clone(), r.rays.to_string()];
        row.extend(work_cells(&r.work_per_ray));
        row.extend([
            r.cap_hits.to_string(),
            r.primitives.to_string(),
            kib(r.geometry_bytes),
            kib(r.bvh_bytes),
            kib(r.geometry_bytes + r.bvh_bytes),
        ]);
        rows.push(row);
    }
    let mut out = aligned(&rows);
    out += "(work per ray of one render: the intersectors' boxes, sub-patches split, clipping \
            and Newton iterations, triangle tests; BVH traversal steps are not counted; \
            embree-ref counts vertices and indices only)\n";
    out
}

/// A warning when embree-ref's hit count is more than 1 % of the pixels away from every
/// method's (same view, same surface: they differ only along the silhouette).
fn view_mismatch(report: &Report) -> Option<String> {
    let embree = report.embree.iter().find_map(|e| e.hits)?;
    let ours: Vec<u64> = report.runs.iter().filter_map(|r| r.hits).collect();
    let pixels = u64::from(report.width) * u64::from(report.height);
    let close = |h: u64| h.abs_diff(embree) * 100 <= pixels;
    if ours.is_empty() || ours.iter().copied().any(close) {
        return None;
    }
    Some(format!(
        "warning: embree-ref hit {embree} pixels, the methods {}: is it tracing the same view?\n",
        ours.iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    ))
}

/// The `--scaling` report: per grid, one row per method, then embree-ref's rows.
pub fn scaling_table(report: &ScalingReport) -> String {
    let mut out = format!(
        "patchtrace bench --scaling: k x k tea sets ({} patches each) seen from the front, \
         50 degrees above, at {}x{}, {} spp, {} integrator, {}; best of {} renders; \
         tolerance {:e}, {}\n",
        report.patches_per_set,
        report.width,
        report.height,
        report.spp,
        report.integrator,
        threads_text(report.threads),
        report.repeat,
        report.tolerance,
        tessellation_text(report.tess_grid, report.tess_tolerance),
    );
    out += &machine_line(&report.machine);
    if !report.embree.is_empty() {
        out += &format!(
            "embree-ref: each grid in world space as one .bpt, tessellated {}x{}, same camera; \
             embree-ref-1 traces single rays (rtcIntersect1), embree-ref-8 packets of 8 \
             (rtcIntersect8)\n",
            report.tess_grid, report.tess_grid
        );
    }
    out.push('\n');
    let mut headers = vec![
        "method",
        "grid",
        "patches",
        "build[s]",
        "best[s]",
        "build+best[s]",
        "Mrays/s",
        "ns/ray",
        "hits[%]",
    ];
    headers.extend(WORK_HEADERS);
    headers.extend(["geometry[KiB]", "BVH[KiB]"]);
    let mut rows = vec![cells(&headers)];
    let pixels = f64::from(report.width) * f64::from(report.height);
    let percent = |hits: Option<u64>| optional(hits.map(|h| 100.0 * h as f64 / pixels), 1);
    let ns_per_ray = |mrays: f64| fixed(1e3 / mrays.max(f64::MIN_POSITIVE), 1);
    let grids = unique(&report.rows.iter().map(|r| r.grid).collect::<Vec<_>>());
    let embree_grids = report.embree.iter().map(|e| e.grid);
    let grids = unique(&grids.into_iter().chain(embree_grids).collect::<Vec<_>>());
    for k in grids {
        for r in report.rows.iter().filter(|r| r.grid == k) {
            let mut row = vec![
                r.method.clone(),
                format!("{k}x{k}"),
                r.patches.to_string(),
                fixed(r.build_seconds, 3),
                fixed(r.render_seconds_best, 4),
                fixed(r.build_plus_render_seconds, 3),
                fixed(r.mrays_per_second_best, 2),
                ns_per_ray(r.mrays_per_second_best),
                percent(r.hits),
            ];
            row.extend(work_cells(&r.work_per_ray));
            row.extend([kib(r.geometry_bytes), kib(r.bvh_bytes)]);
            rows.push(row);
        }
        for e in report.embree.iter().filter(|e| e.grid == k) {
            let mut row = vec![
                format!("embree-ref-{}", e.packet),
                format!("{k}x{k}"),
                e.patches.to_string(),
            ];
            if e.skipped.is_some() {
                row.push("skipped".into());
                row.resize(headers.len(), "-".into());
            } else {
                row.extend([
                    optional(e.build_seconds, 3),
                    optional(e.render_seconds_best, 4),
                    optional(e.build_plus_render_seconds, 3),
                    optional(e.mrays_per_second_best, 2),
                    e.mrays_per_second_best.map_or("-".into(), ns_per_ray),
                    percent(e.hits),
                ]);
                row.extend(std::iter::repeat_n("-".to_string(), WORK_HEADERS.len()));
                row.extend([
                    e.geometry_bytes.map_or("-".into(), |b| kib(b as usize)),
                    "-".into(),
                ]);
            }
            rows.push(row);
        }
    }
    out += &aligned(&rows);
    out += "(ns/ray at the given thread count; build+best: the build and the best render, the \
            time to a first image; work per ray as in `patchtrace bench`, BVH traversal steps \
            not counted";
    if !report.embree.is_empty() {
        out += "; embree-ref's build is its tessellation and BVH build, its geometry its \
                vertices and indices, its BVH not counted";
    }
    out += ")\n";
    for s in &report.skipped {
        out += &format!("skipped: {s}\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::report::tests::{embree as sample_embree, run as sample_run};
    use super::super::report::{EmbreeRun, Run, machine};
    use super::*;

    #[test]
    fn a_different_view_is_flagged() {
        let run = |hits| Run {
            rays: 10_000,
            hits: Some(hits),
            ..sample_run("subdivision", 1, 1.0)
        };
        let embree = EmbreeRun {
            hits: Some(5000),
            ..sample_embree(1, 1, 1.0)
        };
        let report = |hits: u64| Report {
            scene: String::new(),
            machine: machine(),
            width: 100,
            height: 100,
            spp: 1,
            integrator: "depth".into(),
            repeat: 1,
            tolerance: 1e-9,
            tess_grid: 64,
            tess_tolerance: None,
            patches: 1,
            embree: vec![EmbreeRun { ..embree }],
            runs: vec![run(hits)],
        };
        // 1 % of 10 000 pixels is 100.
        assert_eq!(view_mismatch(&report(5100)), None);
        assert_eq!(view_mismatch(&report(4900)), None);
        assert!(view_mismatch(&report(5101)).is_some());
        assert!(view_mismatch(&report(4000)).is_some());
    }

    #[test]
    fn aligned_rows_split_back_into_cells() {
        let rows = vec![
            cells(&["method", "Mrays/s"]),
            cells(&["subdivision", "2.62"]),
        ];
        let text = aligned(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0].len(), lines[1].len());
        assert_eq!(
            lines[1].split_whitespace().collect::<Vec<_>>(),
            ["subdivision", "2.62"]
        );
    }
}
