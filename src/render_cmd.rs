//! `patchtrace render`: load a scene, build the acceleration structure, render, write.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Once;
use std::time::Instant;

use anyhow::{Context as _, bail};
use patchtrace_render::output::exit_removing_temporary_files;
use patchtrace_render::{
    Accel, AccelOptions, Format, IntegratorKind, Method, RenderOptions, Scene, Stats, crop_window,
    render, write_image,
};

use crate::cli::{IntegratorArg, MethodArg, RenderArgs};

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Tessellation => Method::Tessellation,
            MethodArg::Subdivision => Method::Subdivision,
            MethodArg::Clipping => Method::Clipping,
        }
    }
}

impl From<IntegratorArg> for IntegratorKind {
    fn from(i: IntegratorArg) -> Self {
        match i {
            IntegratorArg::Shaded => IntegratorKind::Shaded,
            IntegratorArg::Ao => IntegratorKind::Ao,
            IntegratorArg::Depth => IntegratorKind::Depth,
            IntegratorArg::Normals => IntegratorKind::Normals,
            IntegratorArg::Uv => IntegratorKind::Uv,
            IntegratorArg::Id => IntegratorKind::Id,
            IntegratorArg::Cost => IntegratorKind::Cost,
        }
    }
}

/// Whether `a` and `b` name the same file (`b` need not exist yet).
fn same_file(a: &Path, b: &Path) -> bool {
    let canonical = |p: &Path| -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        let parent = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
            _ => std::env::current_dir().ok()?,
        };
        Some(parent.join(p.file_name()?))
    };
    match (canonical(a), canonical(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// Exit status after an interrupt: 128 + SIGINT, as shells report a Ctrl-C'd command.
const INTERRUPTED: i32 = 130;

/// From here on, Ctrl-C, SIGTERM and SIGHUP end the process with status [`INTERRUPTED`]
/// after removing the temporary file of any image being written, so an interrupted render
/// leaves no partial output (images already complete stay). Installed once per process.
fn exit_cleanly_on_interrupt() {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        let handler = || {
            eprintln!("patchtrace: interrupted");
            exit_removing_temporary_files(INTERRUPTED)
        };
        if let Err(e) = ctrlc::set_handler(handler) {
            eprintln!(
                "patchtrace: warning: cannot catch Ctrl-C ({e}); an interrupted write may leave a temporary file"
            );
        }
    });
}

pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    exit_cleanly_on_interrupt();
    if let Some(frames) = args.frames {
        return crate::frames::run(args, frames);
    }
    let start = Instant::now();
    let (mut scene, default_output) = match &args.scene {
        Some(path) => {
            let stem = path
                .file_stem()
                .map_or("render".into(), |s| s.to_string_lossy());
            let scene = Scene::load_at(path, args.time.unwrap_or(0.0))?;
            (scene, PathBuf::from(format!("{stem}.png")))
        }
        None => (Scene::embedded_default()?, PathBuf::from("teapot.png")),
    };
    let output = args.output.clone().unwrap_or(default_output);
    let format = Format::from_path(&output)?;
    if let Some(input) = scene.inputs.iter().find(|i| same_file(i, &output)) {
        bail!(
            "{}: the output would overwrite the input {}; choose another -o",
            output.display(),
            input.display()
        );
    }

    // Command-line overrides of the scene.
    let (mut width, mut height) = (scene.camera.width, scene.camera.height);
    width = args.width.unwrap_or(width);
    height = args.height.unwrap_or(height);
    let mut spp = args.spp.unwrap_or(scene.spp);
    if args.quick {
        width = (width / 4).max(1);
        height = (height / 4).max(1);
        spp = 1;
    }
    patchtrace_render::scene::check_film_limits(width, height, spp).map_err(anyhow::Error::msg)?;
    scene.camera.width = width;
    scene.camera.height = height;
    let window = match args.crop {
        Some(c) => Some(crop_window(width, height, c).with_context(|| {
            format!("--crop {c:?} selects no pixel of a {width}x{height} image")
        })?),
        None => None,
    };
    let integrator: IntegratorKind = args.integrator.map(Into::into).unwrap_or_default();
    let accel_options = AccelOptions {
        method: args.method.map(Into::into).unwrap_or_default(),
        tolerance: args
            .tolerance
            .unwrap_or(patchtrace_patch::DEFAULT_TOLERANCE),
        tess_grid: args.tess_grid.unwrap_or(64),
    };
    let options = RenderOptions {
        integrator,
        spp,
        seed: args.seed.unwrap_or(0),
        window,
        aovs: format == Format::Exr,
        progress: !args.quiet && std::io::stderr().is_terminal(),
    };

    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = args.threads {
        builder = builder.num_threads(n as usize);
    }
    let pool = builder.build().context("cannot start the worker threads")?;
    let load = start.elapsed();

    let reach = scene.camera.eye.abs().max_element();
    let (accel, build, film, counters, render_time) = pool.install(|| {
        let t = Instant::now();
        let accel = Accel::build(&scene.objects, &accel_options, reach);
        let build = t.elapsed();
        let t = Instant::now();
        let (film, counters) = render(&scene, &accel, &options);
        (accel, build, film, counters, t.elapsed())
    });

    let t = Instant::now();
    write_image(&film, &output)?;
    let write = t.elapsed();

    if !args.quiet {
        eprintln!(
            "patchtrace: wrote {} ({}x{}, {} spp, {}, {}) in {:.2} s",
            output.display(),
            film.width,
            film.height,
            spp,
            accel.method().name(),
            integrator.name(),
            start.elapsed().as_secs_f64()
        );
    }
    if args.stats {
        let stats = Stats {
            method: accel.method().name().into(),
            integrator: integrator.name().into(),
            threads: pool.current_num_threads(),
            width: film.width,
            height: film.height,
            spp,
            patches: scene.objects.iter().map(|o| o.patches.len()).sum(),
            primitives: accel.primitive_count(),
            load,
            build,
            render: render_time,
            write,
            counters,
            geometry_bytes: accel.geometry_bytes(),
            bvh_bytes: accel.bvh_bytes(),
        };
        print!("{stats}");
        print!(
            "{}",
            patchtrace_render::scene::deform::deformation_report(&scene)
        );
    }
    Ok(())
}
