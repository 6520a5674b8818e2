//! The `loft` command line: parse arguments, call the library, print errors.
//! Exit codes: 0 success, 1 a comparison exceeded its threshold, 2 bad input
//! or any other error.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};

use loft::accel::Backend;
use loft::output::compare::{CompareRequest, Metric, run_compare};
use loft::output::{exr, obj, png, report};
use loft::render::film::{ComponentFormat, Film};
use loft::render::integrator::{Aovs, RenderControl};
use loft::render::{BuildOptions, RenderSettings, render_scene};
use loft::scene::{self, PatchIntersect, Scene};
use loft::surface::subdiv::{Boundary, CreaseMethod, FVarLinear, Options, Scheme, TriangleSubdivision};

#[derive(Parser)]
#[command(name = "loft", version, about = "Offline path tracer for subdivision and spline surfaces")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Path-trace a Mitsuba 3 XML scene to EXR (and a PNG preview beside it).
    Render(RenderArgs),
    /// Print what a scene holds (shapes, primitives, lights, camera, film).
    Info {
        scene: PathBuf,
        /// Define a scene parameter (`<default name=...>`), as Mitsuba's -D.
        #[arg(short = 'D', value_name = "NAME=VALUE", value_parser = parse_define)]
        define: Vec<(String, String)>,
    },
    /// Write the scene for another renderer.
    Export {
        scene: PathBuf,
        /// Target renderer.
        #[arg(long, value_enum)]
        to: ExportTarget,
        /// Output directory (created if missing).
        #[arg(short, long)]
        output: PathBuf,
        #[arg(short = 'D', value_name = "NAME=VALUE", value_parser = parse_define)]
        define: Vec<(String, String)>,
    },
    /// Compare an image with a reference (EXR); exit 1 when --max is exceeded.
    Compare(CompareArgs),
    /// Render every scene that has a Mitsuba reference, compare, and write
    /// DIR/index.html; exit 1 when a scene fails its check.
    Report(ReportArgs),
    /// Refine an OBJ cage uniformly, exactly as OpenSubdiv does, and write
    /// level N as OBJ in OpenSubdiv's vertex, face-varying and face order.
    Subdivide(SubdivideArgs),
}

#[derive(clap::Args)]
struct ReportArgs {
    /// Output directory (created if missing).
    dir: PathBuf,
    /// Samples per pixel of loft's renders.
    #[arg(long, default_value_t = report::DEFAULT_SPP)]
    spp: u32,
    /// Worker threads [default: all cores]. The images do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Folder of the scenes.
    #[arg(long, default_value = "scenes")]
    scenes: PathBuf,
    /// Folder of the references (with mitsuba/ and embree/ inside).
    #[arg(long, default_value = "renders/reference")]
    references: PathBuf,
}

/// `loft subdivide`: options left out defer to the cage's tag lines, then
/// to the defaults (boundary edge, fvar-linear all, crease-method uniform,
/// triangle-subdivision catmark), as in the OpenSubdiv oracle.
#[derive(clap::Args)]
struct SubdivideArgs {
    /// The OBJ cage (with optional `t` tag and `ec` crease lines).
    cage: PathBuf,
    /// catmark, loop, bilinear, doo-sabin, sqrt3 or butterfly.
    #[arg(long)]
    scheme: Scheme,
    /// First solve for the cage whose limit passes through the cage's
    /// vertices (Halstead, Kass & DeRose 1993; catmark and loop).
    #[arg(long)]
    interpolate: bool,
    /// With --interpolate: refine once and fair the extra freedom (the
    /// output has the faces of the once-refined cage, refined `level` more).
    #[arg(long, requires = "interpolate")]
    fair: bool,
    /// Uniform refinement level (0-10).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=10))]
    level: u32,
    /// Project vertices and UVs to the limit; also write limit normals (`vn`).
    #[arg(long)]
    limit: bool,
    /// none, edge or edge-and-corner.
    #[arg(long)]
    boundary: Option<Boundary>,
    /// none, corners-only, corners-plus1, corners-plus2, boundaries or all.
    #[arg(long)]
    fvar_linear: Option<FVarLinear>,
    /// uniform or chaikin.
    #[arg(long)]
    crease_method: Option<CreaseMethod>,
    /// catmark or smooth.
    #[arg(long)]
    triangle_subdivision: Option<TriangleSubdivision>,
    /// Output OBJ (written to a temporary name, then renamed).
    #[arg(short, long)]
    output: PathBuf,
}

#[derive(Clone, Copy, ValueEnum)]
enum ExportTarget {
    Mitsuba,
    /// Embree 3's tutorial pathtracer XML (SubdivisionMesh, TriangleMesh, lights).
    Embree,
}

#[derive(clap::Args)]
struct RenderArgs {
    scene: PathBuf,
    /// Output EXR [default: renders/<scene-stem>.exr]; a PNG preview is
    /// written beside it.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Samples per pixel [default: the scene's sampler].
    #[arg(long)]
    spp: Option<u32>,
    /// Worker threads [default: all cores]. The image does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Sampler seed [default: the scene's].
    #[arg(long)]
    seed: Option<u64>,
    /// Define a scene parameter (`<default name=...>`), as Mitsuba's -D.
    #[arg(short = 'D', value_name = "NAME=VALUE", value_parser = parse_define)]
    define: Vec<(String, String)>,
    /// Extra EXR layers: albedo, normal, depth (comma separated).
    #[arg(long, value_delimiter = ',', value_enum)]
    aov: Vec<AovName>,
    /// Add the per-pixel variance of the mean as channels variance.R/G/B.
    #[arg(long)]
    variance: bool,
    /// Write the image so far every SECONDS (atomically, under the output name).
    #[arg(long, value_name = "SECONDS")]
    checkpoint: Option<f64>,
    /// Ray-intersection backend.
    #[arg(long, value_enum, default_value_t = AccelName::Bvh)]
    accel: AccelName,
    /// How every patch shape (bezier, nurbs) is intersected, overriding its
    /// `intersect` parameter: Bézier clipping or its tessellation.
    #[arg(long, value_enum)]
    intersect: Option<IntersectName>,
    /// With --accel embree-subdiv: segments per cage edge of Embree's
    /// tessellation (shading uses the exact limit surface).
    #[arg(long, value_name = "SEGMENTS", default_value_t = 32.0)]
    subdiv_rate: f32,
    /// Refuse a scene whose refinement, tessellation or render is estimated
    /// to need more memory than SIZE (e.g. 8G, 512M) [default: 3/4 of
    /// physical memory].
    #[arg(long, value_name = "SIZE", value_parser = scene::budget::parse_size)]
    max_memory: Option<u64>,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum AovName {
    Albedo,
    Normal,
    Depth,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum AccelName {
    /// obvhs-built BVH with loft's 8-wide traversal.
    Bvh,
    /// obvhs's CWBVH with its own traversal.
    Cwbvh,
    /// Embree 3 (needs `--features embree`).
    Embree,
    /// Embree 3, subdividing Catmull-Clark cages natively (needs `--features embree`).
    EmbreeSubdiv,
    /// Embree 3 in its robust mode: watertight triangle test (needs `--features embree`).
    EmbreeRobust,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum IntersectName {
    /// Ray–patch tests by Bézier clipping on the exact surface.
    Clip,
    /// Ray–triangle tests against the shape's tessellation.
    Tessellate,
}

#[derive(clap::Args)]
struct CompareArgs {
    test: PathBuf,
    reference: PathBuf,
    /// Metrics to print (comma separated) [default: all; ztest when the
    /// reference has variance].
    #[arg(long, value_delimiter = ',')]
    metric: Vec<Metric>,
    /// Fail (exit 1) when a metric exceeds this (for psnr: falls below it;
    /// for ztest: the failed fraction of pixels).
    #[arg(long)]
    max: Option<f64>,
    /// Write a false-colour error heatmap PNG.
    #[arg(long, value_name = "OUT.png")]
    diff: Option<PathBuf>,
}

fn parse_define(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((k, v)) if !k.is_empty() => Ok((k.to_string(), v.to_string())),
        _ => Err(format!("expected NAME=VALUE, found `{s}`")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(args).map(|_| ExitCode::SUCCESS),
        Command::Info { scene, define } => info(&scene, &define).map(|_| ExitCode::SUCCESS),
        Command::Export { scene, to: ExportTarget::Mitsuba, output, define } => {
            scene::export::export_mitsuba(&scene, &define, &output)
                .map(|p| {
                    println!("wrote {}", p.display());
                    ExitCode::SUCCESS
                })
                .map_err(anyhow::Error::from)
        }
        Command::Export { scene, to: ExportTarget::Embree, output, define } => load(&scene, &define, None)
            .and_then(|s| Ok(scene::export_embree::export_embree(&s, &output)?))
            .map(|e| {
                println!("wrote {}\nrender with: {}", e.xml.display(), e.command);
                ExitCode::SUCCESS
            }),
        Command::Compare(args) => compare(args),
        Command::Report(args) => run_report(args),
        Command::Subdivide(args) => subdivide(&args).map(|_| ExitCode::SUCCESS),
    };
    result.unwrap_or_else(|e| {
        eprintln!("error: {e:#}");
        ExitCode::from(2)
    })
}

fn load(path: &Path, define: &[(String, String)], max_memory: Option<u64>) -> Result<Scene> {
    let options = scene::LoadOptions { max_memory: max_memory.or_else(scene::budget::default_max_memory) };
    Ok(scene::load_scene_with(path, define, &options)?)
}

fn info(path: &Path, define: &[(String, String)]) -> Result<()> {
    let scene = load(path, define, None)?;
    print!("{}", scene::info::describe(&scene));
    Ok(())
}

fn subdivide(a: &SubdivideArgs) -> Result<()> {
    let opts = Options {
        scheme: a.scheme,
        boundary: a.boundary,
        fvar_linear: a.fvar_linear,
        crease_method: a.crease_method,
        triangle_subdivision: a.triangle_subdivision,
    };
    if a.limit && !a.scheme.has_limit() {
        anyhow::bail!(
            "--limit: scheme {} has no limit projection; refine to a higher level instead",
            a.scheme.name()
        );
    }
    let interpolate = a.interpolate.then_some(a.fair);
    let refined = scene::cage::subdivide_file_interpolated(&a.cage, &opts, a.level, a.limit, interpolate)?;
    obj::write_refined_file(&a.output, &refined).with_context(|| format!("writing {}", a.output.display()))
}

fn compare(args: CompareArgs) -> Result<ExitCode> {
    let mut request = CompareRequest::new(&args.test, &args.reference);
    request.metrics = args.metric;
    request.max = args.max;
    request.diff = args.diff;
    let report = run_compare(&request)?;
    print!("{report}");
    Ok(if report.failed() { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

fn run_report(args: ReportArgs) -> Result<ExitCode> {
    if args.spp == 0 {
        bail!("--spp must be at least 1");
    }
    let scenes = report::find_reference_scenes(&args.scenes, &args.references)?;
    if scenes.is_empty() {
        bail!(
            "no scene in {} has a reference {}/mitsuba/<stem>.exr",
            args.scenes.display(),
            args.references.display()
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("starting threads")?;
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let out = pool.install(|| report::write_report(&args.dir, &scenes, args.spp, &command))?;
    for row in &out.scenes {
        match row {
            Ok(r) => {
                let z = r.compare.ztest.as_ref().map_or(f64::NAN, |z| z.pass_rate);
                let mean = r.compare.get(Metric::Mean).unwrap_or(f64::NAN);
                println!(
                    "{}: {} (z-test pass rate {:.5}, mean {:+.5}, {:.2} s)",
                    r.stem,
                    if r.passed { "pass" } else { "FAIL" },
                    z,
                    mean,
                    r.render_seconds
                );
            }
            Err((stem, e)) => println!("{stem}: ERROR {e}"),
        }
    }
    println!("wrote {} ({} of {} scenes failing)", out.index.display(), out.num_failed(), out.scenes.len());
    Ok(if out.num_failed() > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// Warns about cages whose Embree surface is known to differ from ours
/// (see `loft::accel::subdiv`).
fn warn_embree_subdiv_deviations(scene: &Scene) {
    for shape in &scene.shapes {
        if let scene::Geometry::Subdiv(sd) = &shape.geometry
            && let Ok(m) = loft::accel::SubdivMesh::from_cage(&sd.cage, &sd.options, Default::default(), 1.0)
            && !m.known_deviations.is_empty()
        {
            eprintln!(
                "warning: {}: Embree's surface differs from OpenSubdiv's near cage vertices {:?} \
                 (creases of unequal sharpness meeting, or valence-2 interior vertices)",
                shape.loc, m.known_deviations
            );
        }
    }
}

/// The default output for a scene: `renders/<stem>.exr`.
fn default_output(scene: &Path) -> PathBuf {
    let stem = scene.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or("render".into());
    PathBuf::from("renders").join(format!("{stem}.exr"))
}

/// Writes the EXR and its PNG preview, each atomically.
fn write_outputs(exr_path: &Path, film: &Film, format: ComponentFormat) -> Result<()> {
    exr::write_exr(exr_path, film, format).with_context(|| format!("writing {}", exr_path.display()))?;
    let png_path = exr_path.with_extension("png");
    png::write_png(&png_path, film.width, film.height, &film.rgb)
        .with_context(|| format!("writing {}", png_path.display()))?;
    Ok(())
}

fn render(args: RenderArgs) -> Result<()> {
    let scene = load(&args.scene, &args.define, args.max_memory)?;
    let output = args.output.clone().unwrap_or_else(|| default_output(&args.scene));
    if output.extension().and_then(|e| e.to_str()) != Some("exr") {
        bail!("output {} must end in .exr (the PNG preview is written beside it)", output.display());
    }
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    if args.checkpoint.is_some_and(|s| !(s > 0.0 && s.is_finite())) {
        bail!("--checkpoint needs a positive number of seconds");
    }
    let backend = match args.accel {
        AccelName::Bvh => Backend::Bvh,
        AccelName::Cwbvh => Backend::ObvhsCwbvh,
        AccelName::Embree => Backend::Embree,
        AccelName::EmbreeSubdiv => Backend::EmbreeSubdiv,
        AccelName::EmbreeRobust => Backend::EmbreeRobust,
    };
    if !(args.subdiv_rate >= 1.0 && args.subdiv_rate <= 4096.0) {
        bail!("--subdiv-rate must be between 1 and 4096 segments");
    }
    if backend.native_subdiv() {
        warn_embree_subdiv_deviations(&scene);
    }
    let settings = RenderSettings {
        spp: args.spp,
        seed: args.seed,
        aovs: Aovs {
            albedo: args.aov.contains(&AovName::Albedo),
            normal: args.aov.contains(&AovName::Normal),
            depth: args.aov.contains(&AovName::Depth),
            variance: args.variance,
        },
        build: BuildOptions {
            backend,
            intersect: args.intersect.map(|i| match i {
                IntersectName::Clip => PatchIntersect::Clip,
                IntersectName::Tessellate => PatchIntersect::Tessellate,
            }),
            subdiv_rate: args.subdiv_rate,
        },
    };
    if settings.spp == Some(0) {
        bail!("--spp must be at least 1");
    }
    let threads = args.threads.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().context("starting threads")?;

    // Ctrl-C / SIGTERM: stop after the current pass and write what we have.
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = cancel.clone();
        let _ = ctrlc::set_handler(move || cancel.store(true, Ordering::SeqCst));
    }

    let spp = settings.spp.unwrap_or(scene.sampler.sample_count).max(1);
    let total = u64::from(scene.film.width) * u64::from(scene.film.height) * u64::from(spp);
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(total) };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}% ETA {eta}")
            .expect("valid template"),
    );
    let done = AtomicU64::new(0);
    let progress = |n: u64| {
        let d = done.fetch_add(n, Ordering::Relaxed) + n;
        bar.set_position(d);
    };
    let format = scene.film.component_format;
    let checkpoint_fn = |film: &Film| {
        if let Err(e) = write_outputs(&output, film, format) {
            bar.suspend(|| eprintln!("warning: checkpoint failed: {e:#}"));
        }
    };
    let control = RenderControl {
        progress: &progress,
        cancel: &cancel,
        checkpoint: args.checkpoint.map(|s| (Duration::from_secs_f64(s), &checkpoint_fn as _)),
    };

    let t0 = Instant::now();
    let out = pool.install(|| render_scene(&scene, &settings, &control))?;
    bar.finish_and_clear();
    write_outputs(&output, &out.film, format)?;
    let interrupted = cancel.load(Ordering::SeqCst);

    let secs = out.render_time.as_secs_f64().max(1e-9);
    let f = &out.film;
    let mut line = format!(
        "{}: {}x{} {} spp in {:.2} s ({:.2} s total), {:.2} Msamples/s, {:.2} Mrays/s, {} primitives, BVH {:.0} ms, peak memory {}",
        output.display(),
        f.width,
        f.height,
        f.spp,
        secs,
        t0.elapsed().as_secs_f64(),
        out.stats.samples as f64 / secs / 1e6,
        out.stats.rays as f64 / secs / 1e6,
        out.num_primitives,
        out.build_time.as_secs_f64() * 1e3,
        peak_memory(),
    );
    if out.stats.nonfinite > 0 {
        line += &format!(", {} non-finite samples dropped", out.stats.nonfinite);
    }
    if interrupted {
        line += &format!(" (interrupted at {} of {spp} spp)", f.spp);
    }
    println!("{line}");
    Ok(())
}

/// Peak resident memory of this process (VmHWM), or "n/a".
fn peak_memory() -> String {
    loft::scene::budget::peak_resident_bytes().map_or_else(|| "n/a".into(), loft::scene::budget::format_bytes)
}
