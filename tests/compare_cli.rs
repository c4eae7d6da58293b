//! `patchtrace compare --json` on the deformed teapot: the table holds every method and the
//! approximate-against-exact FFD measure.

use std::process::Command;

#[test]
fn compare_reports_methods_and_deformation_error() {
    let out_dir = std::env::temp_dir().join(format!("patchtrace-compare-{}", std::process::id()));
    let output = Command::new(env!("CARGO_BIN_EXE_patchtrace"))
        .args([
            "compare",
            "scenes/deformed.toml",
            "--width",
            "32",
            "--height",
            "24",
            "--json",
        ])
        .arg("--out-dir")
        .arg(&out_dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run patchtrace compare");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&output.stdout).expect("stdout is one JSON document");
    let methods: Vec<&str> = report["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["method"].as_str().unwrap())
        .collect();
    for m in ["reference", "subdivision", "clipping", "tessellation"] {
        assert!(methods.contains(&m), "{m} missing from {methods:?}");
    }
    let deformations = report["deformations"].as_array().unwrap();
    assert_eq!(deformations.len(), 1);
    let (sampled, bound) = (
        deformations[0]["max_deviation"].as_f64().unwrap(),
        deformations[0]["bound"].as_f64().unwrap(),
    );
    // A 1-radian twist is far from affine: control-point deformation must be visibly off,
    // and the sampled maximum can never exceed the certified bound.
    assert!(
        sampled > 1e-3 && sampled <= bound,
        "{sampled} vs bound {bound}"
    );
    let _ = std::fs::remove_dir_all(&out_dir);
}

/// A method over `--max-memory` stops compare and bench before anything is traced or
/// written, naming the method; adaptive tessellation is named in the bench's table.
#[test]
fn compare_and_bench_refuse_a_method_over_the_memory_budget() {
    let dir = std::env::temp_dir().join(format!("patchtrace-budget-{}", std::process::id()));
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_patchtrace"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("run patchtrace")
    };
    let out_dir = dir.to_str().unwrap();
    let size = ["--width", "32", "--height", "24", "--max-memory", "2M"];
    let compare = run(&[
        &["compare", "--methods", "tessellation", "--out-dir", out_dir][..],
        &size,
    ]
    .concat());
    assert_eq!(compare.status.code(), Some(1));
    let err = String::from_utf8_lossy(&compare.stderr);
    assert!(
        err.contains("--method tessellation would need about"),
        "{err}"
    );
    assert!(!dir.exists(), "compare made {}", dir.display());
    let bench = run(&[
        &["bench", "--methods", "tessellation", "--repeat", "1"][..],
        &size,
    ]
    .concat());
    assert_eq!(bench.status.code(), Some(1));
    let err = String::from_utf8_lossy(&bench.stderr);
    assert!(
        err.contains("--method tessellation would need about"),
        "{err}"
    );
    let adaptive = [
        "bench",
        "--methods",
        "tessellation",
        "--repeat",
        "1",
        "--tess-tolerance",
        "1e-2",
        "--threads",
        "1",
    ];
    let bench = run(&[&adaptive[..], &size].concat());
    let text = String::from_utf8_lossy(&bench.stdout);
    assert!(
        bench.status.success(),
        "{}",
        String::from_utf8_lossy(&bench.stderr)
    );
    assert!(
        text.contains("tessellation adaptive to 1e-2 of each object's size"),
        "{text}"
    );
}

mod support;

/// `compare --convergence` at a tiny size: the JSON report holds the series of every
/// method, whose relative MSE falls as the samples rise (variance ∝ 1/spp: expected ×0.27
/// from 1 to 4 spp and ×0.29 from 4 to 16 against a 256-spp reference, so ×0.6 is far from
/// the noise of the estimate); the plot is a PNG of the requested size that is not one
/// colour; the baseline's curves can be overlaid.
#[test]
fn convergence_reports_falling_error_and_plots_it() {
    let dir = support::temp_dir("convergence");
    let run = |args: &[&str]| support::patchtrace_in(args, &dir);
    let common = [
        "compare",
        "--convergence",
        "--width",
        "32",
        "--height",
        "24",
        "--methods",
        "tessellation,subdivision",
        "--reference-spp",
        "256",
        "--spp",
        "1,4,16",
        "--repeat",
        "1",
        "--threads",
        "2",
        "--quiet",
    ];
    let out = run(&[&common[..], &["--json-file", "c.json", "--plot", "c.png"]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("relMSE"), "{table}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("c.json")).unwrap()).unwrap();
    assert_eq!(report["reference"]["spp"], 256);
    assert_eq!(report["reference"]["method"], "tessellation");
    let methods = report["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 2);
    for m in methods {
        let points = m["points"].as_array().unwrap();
        let spp: Vec<u64> = points.iter().map(|p| p["spp"].as_u64().unwrap()).collect();
        assert_eq!(spp, [1, 4, 16]);
        let errors: Vec<f64> = points
            .iter()
            .map(|p| p["rel_mse"].as_f64().unwrap())
            .collect();
        assert!(errors[0] > 0.0, "{errors:?}");
        for w in errors.windows(2) {
            assert!(w[1] < 0.6 * w[0], "{}: {errors:?}", m["method"]);
        }
        assert!(points.iter().all(|p| p["seconds"].as_f64().unwrap() > 0.0));
    }

    let png = image::open(dir.join("c.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (800, 600));
    let first = *png.get_pixel(0, 0);
    assert!(png.pixels().any(|p| *p != first), "the plot is one colour");

    let out = run(&[
        &common[..],
        &[
            "--plot",
            "b.png",
            "--plot-size",
            "300x200",
            "--baseline",
            "c.json",
        ],
    ]
    .concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = image::open(dir.join("b.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (300, 200));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad convergence options stop compare with an error naming what is wrong, before any
/// render, and leave no file behind.
#[test]
fn convergence_refuses_bad_options_and_writes_nothing() {
    let dir = support::temp_dir("convergence-bad");
    std::fs::write(dir.join("old.json"), "{\"not\": \"a report\"}").unwrap();
    let base = [
        "compare",
        "--width",
        "8",
        "--height",
        "8",
        "--json-file",
        "out.json",
    ];
    for (extra, expected) in [
        (&["--convergence", "--plot", "p.gif"][..], "expected a .png"),
        (
            &["--convergence", "--plot", "p.png", "--plot-size", "20x20"][..],
            "plot size 20x20",
        ),
        (
            &["--convergence", "--plot", "p.png", "--plot-size", "wide"][..],
            "expected WxH",
        ),
        (
            &["--convergence", "--plot", "p.png", "--baseline", "old.json"][..],
            "--baseline old.json: not a report",
        ),
        (
            &[
                "--convergence",
                "--plot",
                "p.png",
                "--baseline",
                "none.json",
            ][..],
            "cannot read none.json",
        ),
        (&["--convergence", "--spp", "0"][..], "--spp"),
        (&["--convergence", "--against", "reference"][..], "oracle"),
        (&["--plot", "p.png"][..], "--convergence"),
        (
            &["--convergence", "--plot", "missing/p.png"][..],
            "does not exist",
        ),
    ] {
        let out = support::patchtrace_in(&[&base[..], extra].concat(), &dir);
        assert!(!out.status.success(), "{extra:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{extra:?}: {err}");
        assert!(!err.contains("panicked"), "{extra:?}: {err}");
        assert_eq!(support::entries(&dir), ["old.json"], "{extra:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
