//! `patchtrace render` from the outside: help, errors, outputs, determinism across threads.
//! Images are tiny (≤ 64×48) so the suite stays fast.

use std::path::{Path, PathBuf};

mod support;
use support::patchtrace_in as patchtrace;

use support::temp_dir;

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")
}

/// A small scene in `dir` referring to the tea set by absolute path.
fn write_scene(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let text = format!(
        r#"[camera]
eye = [0.0, -9.0, 4.0]
look_at = [0.2, 0.0, 1.4]
up = [0.0, 0.0, 1.0]
fov = 35.0

[film]
width = 48
height = 36
spp = 2
{extra}
[[object]]
model = "{}"
material = "porcelain"
"#,
        assets().join("teapot.bpt").display()
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn help_lists_the_render_options() {
    let dir = temp_dir("help");
    let top = patchtrace(&["--help"], &dir);
    assert!(top.status.success());
    assert!(String::from_utf8_lossy(&top.stdout).contains("render"));
    let out = patchtrace(&["render", "--help"], &dir);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for option in [
        "--output",
        "--method",
        "--tolerance",
        "--tess-grid",
        "--integrator",
        "--width",
        "--height",
        "--spp",
        "--threads",
        "--seed",
        "--quick",
        "--crop",
        "--pieces",
        "--piece",
        "--job",
        "--stats",
        "--quiet",
    ] {
        assert!(
            text.contains(option),
            "render --help lacks {option}:\n{text}"
        );
    }
    for value in [
        "tessellation",
        "subdivision",
        "clipping",
        "shaded",
        "ao",
        "depth",
        "normals",
        "uv",
        "id",
        "cost",
    ] {
        assert!(text.contains(value), "render --help lacks {value}");
    }
}

#[test]
fn bad_scene_fails_with_one_line_and_writes_nothing() {
    let dir = temp_dir("bad");
    let scene = write_scene(&dir, "bad.toml", "frobnicate = 3\n");
    let out = patchtrace(&["render", scene.to_str().unwrap(), "-o", "out.png"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    // `frobnicate` is line 11, column 1, inside [film].
    assert!(
        err.contains("bad.toml:11:1: unknown field `frobnicate`"),
        "{err}"
    );
    assert_eq!(files_in(&dir), ["bad.toml"]);
}

#[test]
fn a_method_over_the_memory_budget_is_refused_before_building() {
    let dir = temp_dir("budget");
    let scene = write_scene(&dir, "s.toml", "");
    let refused = [
        "render",
        "s.toml",
        "-o",
        "out.png",
        "--method",
        "tessellation",
        "--max-memory",
        "2M",
    ];
    let out = patchtrace(&refused, &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("--method tessellation would need about")
            && err.contains("--max-memory allows 2.0 MiB")
            && err.contains("--tess-tolerance"),
        "{err}"
    );
    assert_eq!(files_in(&dir), ["s.toml"]);
    // The same teapot and ground fit the same budget with an exact method (~0.9 MiB).
    let fits = [
        "render",
        "s.toml",
        "-o",
        "out.png",
        "--method",
        "subdivision",
    ];
    let out = patchtrace(
        &[&fits[..], &["--max-memory", "2M", "--quick", "--stats"]].concat(),
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stats = String::from_utf8_lossy(&out.stdout);
    assert!(
        stats.contains("Total as estimated before the build"),
        "{stats}"
    );
    assert_eq!(files_in(&dir), ["out.png", "s.toml"]);
    let _ = scene;
    // The scene file's budget, overridden by the command line's.
    write_scene(&dir, "b.toml", "[render]\nmax_memory = \"2M\"\n");
    let out = patchtrace(
        &[
            "render",
            "b.toml",
            "-o",
            "b.png",
            "--method",
            "tessellation",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("render.max_memory allows 2.0 MiB"), "{err}");
    assert_eq!(files_in(&dir), ["b.toml", "out.png", "s.toml"]);
    let wider = [
        "render",
        "b.toml",
        "-o",
        "b.png",
        "--method",
        "tessellation",
        "--quick",
    ];
    let out = patchtrace(&[&wider[..], &["--max-memory", "1G"]].concat(), &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn missing_model_fails_naming_both_files() {
    let dir = temp_dir("missing");
    let scene = write_scene(&dir, "s.toml", "");
    let text = std::fs::read_to_string(&scene)
        .unwrap()
        .replace("teapot.bpt", "nothere.bpt");
    std::fs::write(&scene, text).unwrap();
    let out = patchtrace(&["render", "s.toml", "-o", "out.png"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("nothere.bpt") && err.contains("s.toml:13:9"),
        "{err}"
    );
    assert_eq!(files_in(&dir), ["s.toml"]);
}

#[test]
fn output_may_not_overwrite_an_input() {
    let dir = temp_dir("overwrite");
    // A scene file whose name looks like an image.
    let scene = write_scene(&dir, "scene.png", "");
    let before = std::fs::read(&scene).unwrap();
    let out = patchtrace(&["render", "scene.png", "-o", "./scene.png"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("overwrite the input"));
    assert_eq!(std::fs::read(&scene).unwrap(), before);
}

#[test]
fn unknown_output_format_is_refused_before_rendering() {
    let dir = temp_dir("format");
    write_scene(&dir, "s.toml", "");
    let out = patchtrace(&["render", "s.toml", "-o", "out.jpg"], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains(".png or .exr"));
    assert_eq!(files_in(&dir), ["s.toml"]);
}

#[test]
fn png_is_identical_for_one_and_two_threads_and_quiet_is_silent() {
    let dir = temp_dir("threads");
    write_scene(&dir, "s.toml", "");
    let mut images = Vec::new();
    for threads in ["1", "2"] {
        let name = format!("t{threads}.png");
        let out = patchtrace(
            &[
                "render",
                "s.toml",
                "-o",
                &name,
                "--threads",
                threads,
                "--quiet",
            ],
            &dir,
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            out.stderr.is_empty(),
            "--quiet printed {:?}",
            String::from_utf8_lossy(&out.stderr)
        );
        images.push(std::fs::read(dir.join(&name)).unwrap());
    }
    assert_eq!(images[0], images[1]);
    let img = image::load_from_memory(&images[0]).unwrap();
    assert_eq!((img.width(), img.height()), (48, 36));
    assert_eq!(files_in(&dir), ["s.toml", "t1.png", "t2.png"]);
}

#[test]
fn exr_crop_and_stats() {
    let dir = temp_dir("exr");
    write_scene(&dir, "s.toml", "");
    let out = patchtrace(
        &[
            "render",
            "s.toml",
            "-o",
            "c.exr",
            "--crop",
            "0.25,0.75,0.5,1",
            "--integrator",
            "depth",
            "--spp",
            "1",
            "--stats",
            "--quiet",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stats = String::from_utf8_lossy(&out.stdout);
    for line in [
        "Load",
        "Build",
        "Render",
        "Write",
        "Camera",
        "Mrays/s",
        "Newton iterations",
        "Geometry",
    ] {
        assert!(stats.contains(line), "stats lack {line}:\n{stats}");
    }
    let image = exr::prelude::read_first_flat_layer_from_file(dir.join("c.exr")).unwrap();
    let size = image.layer_data.size;
    assert_eq!((size.0, size.1), (24, 18));
    let names: Vec<String> = image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    for ch in [
        "A", "B", "G", "N.X", "N.Y", "N.Z", "R", "Z", "cost", "id", "u", "v",
    ] {
        assert!(
            names.iter().any(|n| n == ch),
            "no channel {ch} in {names:?}"
        );
    }
}

#[test]
fn every_method_and_integrator_renders() {
    let dir = temp_dir("methods");
    write_scene(&dir, "s.toml", "");
    for method in ["tessellation", "subdivision", "clipping"] {
        for integrator in ["shaded", "ao", "depth", "normals", "uv", "id", "cost"] {
            let name = format!("{method}-{integrator}.png");
            let out = patchtrace(
                &[
                    "render",
                    "s.toml",
                    "-o",
                    &name,
                    "--method",
                    method,
                    "--integrator",
                    integrator,
                    "--width",
                    "16",
                    "--height",
                    "12",
                    "--spp",
                    "1",
                    "--tess-grid",
                    "8",
                    "--quiet",
                ],
                &dir,
            );
            assert!(
                out.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}

#[test]
fn embedded_scene_writes_teapot_png_in_the_current_directory() {
    let dir = temp_dir("embedded");
    let out = patchtrace(
        &[
            "render",
            "--quick",
            "--width",
            "64",
            "--height",
            "48",
            "--method",
            "tessellation",
            "--tess-grid",
            "8",
            "--quiet",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(dir.join("teapot.png")).unwrap();
    // --quick: a quarter of the resolution per axis.
    assert_eq!((img.width(), img.height()), (16, 12));
}

/// `--stats` times the render's phases without changing the image: the PNG is byte for
/// byte the one rendered without it (at 1 and 2 threads), and the phase table lists every
/// phase with a non-negative time, shares summing to 100 % and camera rays taking time.
#[test]
fn stats_time_the_phases_and_change_no_pixel() {
    let dir = temp_dir("phases");
    write_scene(&dir, "s.toml", "");
    let run = |output: &str, threads: &str, stats: bool| {
        let mut args = vec!["render", "s.toml", "-o", output, "--threads", threads];
        args.extend(["--quiet"]);
        if stats {
            args.push("--stats");
        }
        let out = patchtrace(&args, &dir);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        (
            std::fs::read(dir.join(output)).unwrap(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
        )
    };
    let (plain, _) = run("plain.png", "1", false);
    let (timed1, stats) = run("timed1.png", "1", true);
    let (timed2, _) = run("timed2.png", "2", true);
    assert!(plain == timed1, "--stats changed the image");
    assert!(plain == timed2, "--stats at 2 threads changed the image");

    let phases = [
        "camera rays",
        "shadow rays (any-hit)",
        "bounce rays",
        "shading (BSDF, lights)",
        "film",
        "other",
    ];
    let mut seconds = Vec::new();
    let mut shares = Vec::new();
    for phase in phases {
        let line = stats
            .lines()
            .find(|l| l.trim_start().starts_with(phase))
            .unwrap_or_else(|| panic!("no phase `{phase}` in:\n{stats}"));
        let fields: Vec<&str> = line[line.find(phase).unwrap() + phase.len()..]
            .split_whitespace()
            .collect();
        assert_eq!(fields.len(), 2, "{line}");
        let s: f64 = fields[0].parse().unwrap();
        let share: f64 = fields[1].trim_end_matches('%').parse().unwrap();
        assert!(s >= 0.0 && share >= 0.0, "{line}");
        seconds.push(s);
        shares.push(share);
    }
    // Six shares printed to 0.1 % each round by at most 0.05 %.
    let sum: f64 = shares.iter().sum();
    assert!(
        (sum - 100.0).abs() <= 0.3 + 1e-9,
        "shares sum to {sum}:\n{stats}"
    );
    // Printed to the millisecond: the tiny render's camera rays are shown by their share.
    assert!(shares[0] > 0.0, "no camera-ray time:\n{stats}");
}
