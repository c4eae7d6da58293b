//! `patchtrace bench` from the outside: the tables and the JSON name every method and thread
//! count with positive figures, embree-ref is called per thread count and packet size with
//! the scene's view (a stand-in script records how), `--scaling` grows the tea-set grid and
//! hands embree-ref each grid or says why not, bad arguments fail. The real embree-ref runs
//! where one is found (`EMBREE_REF`, or `../shared/tools/embree-ref/embree_ref` beside the
//! repository); without one those tests say so and pass. Views are tiny (≤ 64×48, one render
//! each) and nothing is timed.

use std::path::{Path, PathBuf};
use std::process::Output;

use patchtrace_render::Method;
use serde_json::Value;

mod support;
use support::patchtrace_in as patchtrace;

use support::temp_dir;

fn stdout(out: &Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap();
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}\n{text}", path.display()))
}

/// The rows of the first table whose first cell is `name`, split into cells.
fn rows<'a>(table: &'a str, name: &str) -> Vec<Vec<&'a str>> {
    table
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .filter(|cells| cells.first() == Some(&name))
        .collect()
}

fn number(cell: &str) -> f64 {
    cell.parse()
        .unwrap_or_else(|_| panic!("`{cell}` is not a number"))
}

fn field(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing or not a number in {v}"))
}

#[test]
fn every_method_and_thread_count_is_reported() {
    let dir = temp_dir("all");
    let out = patchtrace(
        &[
            "bench",
            "--width",
            "64",
            "--height",
            "48",
            "--repeat",
            "1",
            "--threads",
            "2,1",
            "--json",
            "b.json",
            "--quiet",
        ],
        &dir,
    );
    let table = stdout(&out);
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        table.contains("at 64x48, 1 spp, depth integrator"),
        "{table}"
    );
    for method in Method::ALL {
        check_method_rows(&table, method);
    }
    let hits = check_report_of_every_run(&json(&dir.join("b.json")));
    // Every method sees the same teapot from the same camera: hit counts agree to a few
    // silhouette pixels (tessellation moves the silhouette by up to a chord's sagitta).
    let (lo, hi) = hits.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &h| {
        (lo.min(h), hi.max(h))
    });
    assert!(lo > 0.0 && hi - lo <= 0.02 * hi, "{hits:?}");
}

/// `method`'s rows of the bench table at 64×48 without embree-ref: two speed rows (1 and 2
/// threads, in that order) and one work-and-memory row.
fn check_method_rows(table: &str, method: Method) {
    let rows = rows(table, method.name());
    assert_eq!(rows.len(), 3, "{}:\n{table}", method.name());
    for (row, threads) in rows[..2].iter().zip(["1", "2"]) {
        check_speed_row(row, threads);
    }
    check_work_row(&rows[2]);
}

/// A speed row at `threads` threads: times, Mrays/s, no embree-ref ratios, the speed-up
/// and the hits.
fn check_speed_row(row: &[&str], threads: &str) {
    assert_eq!(row.len(), 11, "{row:?}");
    assert_eq!(row[1], threads, "{row:?}");
    for &cell in &row[2..5] {
        assert!(number(cell) >= 0.0, "{row:?}");
    }
    for &cell in &row[5..7] {
        assert!(number(cell) > 0.0, "Mrays/s in {row:?}");
    }
    assert_eq!(&row[7..9], ["-", "-"], "no embree-ref, no ratios: {row:?}");
    // The speed-up is given against the fewest threads only.
    assert_eq!(row[9] == "-", threads == "1", "{row:?}");
    assert!(number(row[10]) > 0.0, "hits in {row:?}");
}

/// The work-and-memory row at 64×48: the rays, work per ray and bytes.
fn check_work_row(work: &[&str]) {
    assert_eq!(work.len(), 13, "{work:?}");
    assert_eq!(work[1], "3072", "one camera ray per pixel: {work:?}");
    assert!(number(work[7]) > 0.0, "work per ray in {work:?}");
    for &cell in &work[10..13] {
        assert!(number(cell) > 0.0, "bytes in {work:?}");
    }
}

/// The JSON report at 64×48 on 1 and 2 threads: the view, and one run per method and
/// thread count. Returns the runs' hit counts.
fn check_report_of_every_run(report: &Value) -> Vec<f64> {
    assert_eq!(report["width"], 64);
    assert_eq!(report["spp"], 1);
    assert_eq!(report["integrator"], "depth");
    assert_eq!(report["patches"], 32);
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), Method::ALL.len() * 2);
    let mut hits = Vec::new();
    for method in Method::ALL {
        for threads in [1, 2] {
            hits.push(check_run(the_run(runs, method, threads), threads));
        }
    }
    hits
}

/// The one run of `method` at `threads` threads.
fn the_run(runs: &[Value], method: Method, threads: u32) -> &Value {
    let matching: Vec<&Value> = runs
        .iter()
        .filter(|r| r["method"] == method.name() && r["threads"] == threads)
        .collect();
    assert_eq!(matching.len(), 1, "{} at {threads}", method.name());
    matching[0]
}

/// A run of one render of 64×48 pixels without embree-ref, at `threads` threads; returns
/// its hits.
fn check_run(r: &Value, threads: u32) -> f64 {
    assert_eq!(r["rays"], 3072);
    assert_eq!(r["render_seconds"].as_array().unwrap().len(), 1);
    assert!(field(r, "mrays_per_second_best") > 0.0);
    // Mrays/s is rays over the best render time, as `render --stats` computes it.
    let expected = 3072.0 / field(r, "render_seconds_best") / 1e6;
    assert!(
        (field(r, "mrays_per_second_best") / expected - 1.0).abs() < 1e-9,
        "{r}"
    );
    assert!(field(&r["work_per_ray"], "total") > 0.0);
    assert!(field(r, "geometry_bytes") > 0.0 && field(r, "bvh_bytes") > 0.0);
    assert_eq!(r["speedup"].is_null(), threads == 1, "{r}");
    assert!(r["ratio_to_embree_packet1"].is_null());
    assert!(r["ratio_to_embree_packet8"].is_null());
    field(r, "hits")
}

/// A stand-in for embree-ref: records its arguments and the patch count of the model it is
/// given, and prints embree-ref's report with a fixed throughput, twice as high with
/// `--packet 8` (whose report says so, as embree-ref's does).
#[cfg(unix)]
fn fake_embree(dir: &Path) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let script = dir.join("fake_embree.sh");
    std::fs::write(
        &script,
        format!(
            r#"#!/bin/sh
echo "$@" >> "{dir}/args.txt"
cp "$1" "{dir}/model.bpt"
head -n 1 "$1" >> "{dir}/patches.txt"
echo "model $1 patches 32 tess 64 triangles 262144"
echo "tessellate_s 0.0100 build_s 0.0200"
echo "geometry_bytes 4718592"
echo "threads $OMP_NUM_THREADS image 64x48 hits 1000"
case "$*" in
  *"--packet 8"*) echo "trace_s 0.00100 mrays_per_s 3.072 (rtcIntersect8 packets)" ;;
  *) echo "trace_s 0.00200 mrays_per_s 1.536" ;;
esac
"#,
            dir = dir.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    script
}

#[cfg(unix)]
#[test]
fn embree_ref_gets_the_scene_view_per_thread_count() {
    let dir = temp_dir("embree");
    let script = fake_embree(&dir);
    let out = patchtrace(
        &[
            "bench",
            "--width",
            "64",
            "--height",
            "48",
            "--repeat",
            "2",
            "--threads",
            "1,2",
            "--methods",
            "clipping",
            "--embree",
            script.to_str().unwrap(),
            "--json",
            "e.json",
            "--quiet",
        ],
        &dir,
    );
    check_embree_table(&stdout(&out));

    // One call per thread count and packet size, each with the whole view.
    let args = std::fs::read_to_string(dir.join("args.txt")).unwrap();
    let calls: Vec<Vec<&str>> = args
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(calls.len(), 4, "{args}");
    for (call, packet) in calls.iter().zip([1.0, 8.0, 1.0, 8.0]) {
        check_embree_call(call);
        assert_eq!(flag_values(call, "--packet", 1), [packet], "{call:?}");
    }
    // The model handed over is the scene's 32 patches.
    let model = std::fs::read_to_string(dir.join("model.bpt")).unwrap();
    assert_eq!(model.lines().next(), Some("32"));

    check_embree_report(&json(&dir.join("e.json")));
}

/// The table with the stand-in's rows, and the warning that its hits are not the methods'.
fn check_embree_table(table: &str) {
    // Per packet size, a speed row per thread count; one memory row.
    let single = rows(table, "embree-ref-1");
    let packets = rows(table, "embree-ref-8");
    assert_eq!((single.len(), packets.len()), (2, 2), "{table}");
    assert_eq!(rows(table, "embree-ref").len(), 1, "{table}");
    for row in &single {
        assert_eq!(
            (row[5], row[7], row[8]),
            ("1.54", "1.00", "0.50"),
            "{table}"
        );
    }
    for row in &packets {
        assert_eq!(
            (row[5], row[7], row[8]),
            ("3.07", "2.00", "1.00"),
            "{table}"
        );
    }
    // The stand-in's speed does not grow with threads.
    assert_eq!((single[1][9], packets[1][9]), ("1.00", "1.00"), "{table}");
    let clipping = rows(table, "clipping");
    assert!(
        number(clipping[0][7]) > 0.0 && number(clipping[0][8]) > 0.0,
        "{table}"
    );
    // The stand-in's 1000 hits are not the teapot's ~830 pixels at 64×48: the table says so.
    assert!(
        table.contains("warning: embree-ref hit 1000 pixels, the methods"),
        "{table}"
    );
}

/// The `n` numbers after `flag` in the arguments of one embree-ref call.
fn flag_values(call: &[&str], flag: &str, n: usize) -> Vec<f64> {
    let k = call
        .iter()
        .position(|a| *a == flag)
        .unwrap_or_else(|| panic!("{flag}: {call:?}"));
    call[k + 1..k + 1 + n].iter().map(|a| number(a)).collect()
}

/// One embree-ref call: the bench's grid, size and repeats, and the view of
/// scenes/bench-teapot.toml: eye (0, −9, 4), look at (0.2, 0, 1.4), up z, fov 35°.
fn check_embree_call(call: &[&str]) {
    let after = |flag: &str, n: usize| flag_values(call, flag, n);
    assert_eq!(after("--tess", 1), [64.0]);
    assert_eq!(after("--width", 1), [64.0]);
    assert_eq!(after("--height", 1), [48.0]);
    assert_eq!(after("--repeat", 1), [2.0]);
    assert_eq!(after("--eye", 3), [0.0, -9.0, 4.0]);
    let forward = [0.2 - 0.0, 0.0 + 9.0, 1.4 - 4.0];
    check_look(&after("--look", 3), forward);
    check_up(&after("--up", 3), forward);
    assert!((after("--fov", 1)[0] - 35.0).abs() < 1e-9);
}

/// The look-at point is one unit along the view direction `forward` from the eye.
fn check_look(look: &[f64], forward: [f64; 3]) {
    let norm = forward.iter().map(|x| x * x).sum::<f64>().sqrt();
    let eye = [0.0, -9.0, 4.0];
    for k in 0..3 {
        assert!(
            (look[k] - eye[k] - forward[k] / norm).abs() < 1e-12,
            "{look:?}"
        );
    }
}

/// The film's up: a unit vector ⊥ the view `forward`, in the plane of the view and z,
/// upwards.
fn check_up(up: &[f64], forward: [f64; 3]) {
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let up = [up[0], up[1], up[2]];
    let side = [forward[1], -forward[0], 0.0]; // forward × z
    assert!((dot(up, up) - 1.0).abs() < 1e-12, "{up:?}");
    assert!(
        dot(up, forward).abs() < 1e-12 && dot(up, side).abs() < 1e-12,
        "{up:?}"
    );
    assert!(up[2] > 0.0, "{up:?}");
}

/// The JSON report: embree-ref's figures per thread count and packet size, and each run's
/// ratio to both packet sizes.
fn check_embree_report(report: &Value) {
    let embree = report["embree"].as_array().unwrap();
    assert_eq!(embree.len(), 4);
    for (e, (threads, packet)) in embree.iter().zip([(1, 1), (1, 8), (2, 1), (2, 8)]) {
        assert_eq!(
            (&e["threads"], &e["packet"]),
            (&threads.into(), &packet.into())
        );
        // The script reports the OMP_NUM_THREADS it was given.
        assert_eq!(e["reported_threads"], threads);
        let mrays = if packet == 1 { 1.536 } else { 3.072 };
        assert_eq!(field(e, "mrays_per_second"), mrays);
        assert!((field(e, "build_seconds") - 0.03).abs() < 1e-12);
        let to_packets = field(e, "ratio_to_embree_packet8");
        assert!((to_packets - mrays / 3.072).abs() < 1e-12, "{e}");
    }
    for r in report["runs"].as_array().unwrap() {
        let mrays = field(r, "mrays_per_second_best");
        for (key, peer) in [
            ("ratio_to_embree_packet1", 1.536),
            ("ratio_to_embree_packet8", 3.072),
        ] {
            let ratio = field(r, key);
            assert!((ratio - mrays / peer).abs() < 1e-9 * ratio, "{key}: {r}");
        }
    }
}

#[test]
fn scaling_grows_the_tea_set_grid() {
    let dir = temp_dir("scaling");
    let out = patchtrace(
        &[
            "bench",
            "--scaling",
            "--max-grid",
            "2",
            "--width",
            "48",
            "--height",
            "36",
            "--repeat",
            "1",
            "--threads",
            "1",
            "--json",
            "s.json",
            "--quiet",
        ],
        &dir,
    );
    let table = stdout(&out);
    let rows = rows(&table, Method::default().name());
    assert_eq!(rows.len(), 2, "{table}");
    for (row, (grid, patches)) in rows.iter().zip([("1x1", "74"), ("2x2", "296")]) {
        assert_eq!(row.len(), 17, "{row:?}");
        assert_eq!((row[1], row[2]), (grid, patches), "{row:?}");
        for &cell in &row[5..9] {
            assert!(number(cell) > 0.0, "{row:?}");
        }
        // Build + best render is the sum of the two (each rounded for the table).
        let sum = number(row[3]) + number(row[4]);
        assert!((number(row[5]) - sum).abs() <= 2e-3, "{row:?}");
        assert!(number(row[14]) > 0.0, "work per ray in {row:?}");
    }
    assert!(rows.iter().all(|r| !r[0].starts_with("embree")), "{table}");
    let report = json(&dir.join("s.json"));
    assert_eq!(report["patches_per_set"], 74);
    let rows = report["rows"].as_array().unwrap();
    let patches: Vec<f64> = rows.iter().map(|r| field(r, "patches")).collect();
    assert_eq!(patches, [74.0, 296.0]);
    for r in rows {
        assert_eq!(field(r, "copies"), field(r, "grid").powi(2));
        assert_eq!(r["rays"], 48 * 36);
        assert!(field(r, "hits") > 0.0, "the camera sees the grid: {r}");
        assert!(field(r, "geometry_bytes") > 0.0);
        let sum = field(r, "build_seconds") + field(r, "render_seconds_best");
        assert!(
            (field(r, "build_plus_render_seconds") - sum).abs() < 1e-9,
            "{r}"
        );
    }
    assert_eq!(report["embree"].as_array().unwrap().len(), 0);
    // Four times the patches take more memory.
    assert!(field(&rows[1], "geometry_bytes") > 3.0 * field(&rows[0], "geometry_bytes"));
}

/// `bench --scaling` with the stand-in for embree-ref on 1×1 and 2×2 tea sets, at
/// `--max-memory max_memory`: the table, the JSON report and the directory.
#[cfg(unix)]
fn scaling_with_fake_embree(name: &str, max_memory: &str) -> (PathBuf, String, Value) {
    let dir = temp_dir(name);
    let script = fake_embree(&dir);
    let out = patchtrace(
        &[
            "bench",
            "--scaling",
            "--max-grid",
            "2",
            "--width",
            "48",
            "--height",
            "36",
            "--repeat",
            "1",
            "--threads",
            "1",
            "--methods",
            "subdivision",
            "--embree",
            script.to_str().unwrap(),
            "--max-memory",
            max_memory,
            "--json",
            "s.json",
            "--quiet",
        ],
        &dir,
    );
    let table = stdout(&out);
    let report = json(&dir.join("s.json"));
    (dir, table, report)
}

#[cfg(unix)]
#[test]
fn scaling_hands_embree_ref_each_grid() {
    let (dir, table, report) = scaling_with_fake_embree("scaling-embree", "4G");
    // Per grid and packet size one call, with the grid's patches in one model and the
    // grid's view: from the front, 50° above, 35° of vertical field.
    let patches = std::fs::read_to_string(dir.join("patches.txt")).unwrap();
    assert_eq!(
        patches.lines().collect::<Vec<_>>(),
        ["74", "74", "296", "296"]
    );
    let args = std::fs::read_to_string(dir.join("args.txt")).unwrap();
    let calls: Vec<Vec<&str>> = args
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(calls.len(), 4, "{args}");
    for (call, packet) in calls.iter().zip([1.0, 8.0, 1.0, 8.0]) {
        assert_eq!(flag_values(call, "--packet", 1), [packet], "{call:?}");
        assert_eq!(flag_values(call, "--tess", 1), [64.0], "{call:?}");
        assert_eq!(flag_values(call, "--width", 1), [48.0], "{call:?}");
        assert_eq!(flag_values(call, "--height", 1), [36.0], "{call:?}");
        assert!(
            (flag_values(call, "--fov", 1)[0] - 35.0).abs() < 1e-9,
            "{call:?}"
        );
        let eye = flag_values(call, "--eye", 3);
        let look = flag_values(call, "--look", 3);
        let forward: Vec<f64> = look.iter().zip(&eye).map(|(l, e)| l - e).collect();
        let down = 50f64.to_radians();
        assert!(forward[0].abs() < 1e-12, "{call:?}");
        assert!((forward[1] - down.cos()).abs() < 1e-12, "{call:?}");
        assert!((forward[2] + down.sin()).abs() < 1e-12, "{call:?}");
    }

    // The table: embree-ref's rows after the method's, per grid, in the same columns.
    let names: Vec<&str> = table
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|&n| n == "subdivision" || n.starts_with("embree-ref-"))
        .collect();
    assert_eq!(
        names,
        ["subdivision", "embree-ref-1", "embree-ref-8"].repeat(2),
        "{table}"
    );
    for (name, mrays) in [("embree-ref-1", "1.54"), ("embree-ref-8", "3.07")] {
        for row in rows(&table, name) {
            assert_eq!(row.len(), 17, "{row:?}");
            assert_eq!(row[3], "0.030", "tessellation + BVH build: {row:?}");
            assert_eq!(row[6], mrays, "{row:?}");
            assert_eq!(row[15], "4608.0", "geometry bytes as printed: {row:?}");
            assert_eq!(row[16], "-", "its BVH is not counted: {row:?}");
        }
    }
    assert!(table.contains("its BVH not counted"), "{table}");

    let embree = report["embree"].as_array().unwrap();
    assert_eq!(embree.len(), 4);
    for (e, (grid, packet)) in embree.iter().zip([(1, 1), (1, 8), (2, 1), (2, 8)]) {
        assert_eq!((&e["grid"], &e["packet"]), (&grid.into(), &packet.into()));
        assert!(e["skipped"].is_null(), "{e}");
        assert_eq!(field(e, "patches"), 74.0 * f64::from(grid * grid));
        assert_eq!(
            field(e, "triangles"),
            field(e, "patches") * 64.0 * 64.0 * 2.0
        );
        let trace = if packet == 1 { 0.002 } else { 0.001 };
        assert!((field(e, "build_plus_render_seconds") - 0.03 - trace).abs() < 1e-12);
        assert_eq!(field(e, "geometry_bytes"), 4_718_592.0);
        assert!(field(e, "estimated_bytes") > field(e, "geometry_bytes"));
    }
}

#[cfg(unix)]
#[test]
fn scaling_skips_embree_ref_over_the_memory_budget() {
    // 74 patches at 64×64 are 606 208 triangles, tens of MiB for embree-ref; the exact
    // method's few MiB fit.
    let (dir, table, report) = scaling_with_fake_embree("scaling-skip", "20M");
    assert!(!dir.join("args.txt").exists(), "embree-ref was run");
    for name in ["embree-ref-1", "embree-ref-8"] {
        let rows = rows(&table, name);
        assert_eq!(rows.len(), 2, "{table}");
        for row in rows {
            assert_eq!(row.len(), 17, "{row:?}");
            assert_eq!(row[3], "skipped", "{row:?}");
        }
    }
    for k in ["1x1", "2x2"] {
        let line = format!("skipped: embree-ref on {k}: would need ");
        assert!(table.contains(&line), "{table}");
    }
    assert!(table.contains("--max-memory allows 20.0 MiB"), "{table}");
    assert_eq!(rows(&table, "subdivision").len(), 2, "{table}");
    for e in report["embree"].as_array().unwrap() {
        assert!(
            e["skipped"].as_str().unwrap().starts_with("would need "),
            "{e}"
        );
        assert!(e["mrays_per_second_best"].is_null(), "{e}");
        assert!(field(e, "estimated_bytes") > 20.0 * 1024.0 * 1024.0, "{e}");
    }
}

#[cfg(unix)]
#[test]
fn embree_ref_over_the_memory_budget_is_refused_before_measuring() {
    let dir = temp_dir("embree-budget");
    let script = fake_embree(&dir);
    // The teapot at 64×64 is 262 144 triangles, tens of MiB for embree-ref; subdivision's
    // 1 MiB fits.
    let out = patchtrace(
        &[
            "bench",
            "--width",
            "8",
            "--height",
            "8",
            "--repeat",
            "1",
            "--methods",
            "subdivision",
            "--embree",
            script.to_str().unwrap(),
            "--max-memory",
            "20M",
            "--json",
            "b.json",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("patchtrace: embree-ref would need "),
        "{err}"
    );
    assert!(err.contains("--tess-grid"), "{err}");
    assert!(!dir.join("args.txt").exists() && !dir.join("b.json").exists());
}

/// The real embree-ref: `EMBREE_REF`, else `../shared/tools/embree-ref/embree_ref` beside
/// the repository; `None` (and a note why the test passes untested) if neither is a file.
fn real_embree() -> Option<PathBuf> {
    let candidate = match std::env::var_os("EMBREE_REF") {
        Some(path) => PathBuf::from(path),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/tools/embree-ref/embree_ref"),
    };
    if candidate.is_file() {
        Some(candidate)
    } else {
        eprintln!(
            "skipped: no embree-ref at {} (set EMBREE_REF to its binary)",
            candidate.display()
        );
        None
    }
}

#[test]
fn real_embree_ref_traces_the_same_view_both_ways() {
    let Some(binary) = real_embree() else {
        return;
    };
    let dir = temp_dir("real-embree");
    let out = patchtrace(
        &[
            "bench",
            "--width",
            "64",
            "--height",
            "48",
            "--repeat",
            "1",
            "--threads",
            "1",
            "--methods",
            "tessellation",
            "--embree",
            binary.to_str().unwrap(),
            "--json",
            "r.json",
            "--quiet",
        ],
        &dir,
    );
    let table = stdout(&out);
    // Same hits as the methods (else the table warns), and the same with packets.
    assert!(!table.contains("warning:"), "{table}");
    let report = json(&dir.join("r.json"));
    let embree = report["embree"].as_array().unwrap();
    assert_eq!(embree.len(), 2);
    assert_eq!(embree[0]["hits"], embree[1]["hits"], "{embree:?}");
    assert_eq!(embree[0]["triangles"], 32 * 64 * 64 * 2);
    let r = &report["runs"][0];
    assert!(field(r, "ratio_to_embree_packet1") > 0.0 && field(r, "ratio_to_embree_packet8") > 0.0);
}

#[test]
fn real_embree_ref_runs_on_the_scaling_grid() {
    let Some(binary) = real_embree() else {
        return;
    };
    let dir = temp_dir("real-embree-scaling");
    let out = patchtrace(
        &[
            "bench",
            "--scaling",
            "--max-grid",
            "1",
            "--width",
            "48",
            "--height",
            "36",
            "--repeat",
            "1",
            "--threads",
            "1",
            "--tess-grid",
            "8",
            "--methods",
            "tessellation",
            "--embree",
            binary.to_str().unwrap(),
            "--json",
            "s.json",
            "--quiet",
        ],
        &dir,
    );
    stdout(&out);
    let report = json(&dir.join("s.json"));
    let ours = &report["rows"][0];
    let embree = report["embree"].as_array().unwrap();
    assert_eq!(embree.len(), 2);
    for e in embree {
        // The same 74 patches at 8×8 from the same camera: the triangles and bytes embree-ref
        // prints are those estimated, its hits those of the same tessellation to a few
        // silhouette pixels.
        assert_eq!(field(e, "triangles"), 74.0 * 8.0 * 8.0 * 2.0);
        assert_eq!(field(e, "geometry_bytes"), 74.0 * (81.0 + 128.0) * 12.0);
        let (a, b) = (field(e, "hits"), field(ours, "hits"));
        assert!(a > 0.0 && (a - b).abs() <= 0.02 * b, "{e} vs {ours}");
    }
}

#[test]
fn bad_arguments_fail_without_a_table() {
    let dir = temp_dir("bad");
    // Refused by the argument parser (clap's message: an `error:` line, then a hint).
    for args in [
        &["bench", "--methods", "frobnicate"][..],
        &["bench", "--threads", "0"],
        &["bench", "--repeat", "0"],
        &["bench", "--max-grid", "3"],
        &["bench", "--scaling", "scene.toml"],
    ] {
        let out = patchtrace(args, &dir);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(out.stdout.is_empty(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let out = patchtrace(&["bench", "--methods", "frobnicate"], &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    for m in Method::ALL {
        assert!(err.lines().next().unwrap().contains(m.name()), "{err}");
    }

    // Refused by the bench: one line, exit 1.
    let missing = dir.join("no-such-embree");
    let missing = missing.to_str().unwrap();
    for args in [
        vec!["bench", "no-such-scene.toml"],
        vec!["bench", "--scaling", "--embree", missing, "--quiet"],
        vec!["bench", "--embree", "/bin/true", "--tess-tolerance", "1e-3"],
        // Not embree-ref: what it prints has no throughput.
        vec![
            "bench",
            "--width",
            "8",
            "--height",
            "8",
            "--repeat",
            "1",
            "--methods",
            "clipping",
            "--embree",
            "/bin/echo",
            "--quiet",
        ],
        vec![
            "bench",
            "--width",
            "8",
            "--height",
            "8",
            "--repeat",
            "1",
            "--methods",
            "clipping",
            "--embree",
            missing,
            "--quiet",
        ],
        vec![
            "bench",
            "--width",
            "8",
            "--height",
            "8",
            "--repeat",
            "1",
            "--methods",
            "clipping",
            "--threads",
            "1",
            "--quiet",
            "--json",
            "no-such-dir/b.json",
        ],
    ] {
        let out = patchtrace(&args, &dir);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        assert!(out.stdout.is_empty(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("patchtrace: "), "{args:?}: {err}");
    }
}
