//! The `loft` binary end to end: files written, summary line, determinism
//! across thread counts, the variance channels `loft compare` uses, exit
//! codes (0 ok, 1 threshold exceeded or scene failing, 2 bad input) and
//! messages naming the bad file, and no output left behind on error.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use loft::output::exr_read::read_image;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scene(name: &str) -> PathBuf {
    root().join("scenes").join(name)
}

fn reference(stem: &str) -> PathBuf {
    root().join("renders/reference/mitsuba").join(format!("{stem}.exr"))
}

/// A fresh, empty directory for one test.
fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn loft(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_loft")).current_dir(dir).args(args).output().expect("run loft")
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Files in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn render_writes_exr_and_png_at_the_default_path_and_prints_the_summary() {
    let dir = tmp("default-path");
    let o = loft(&dir, &["render", p(&scene("constant-lit.xml")), "--spp", "4", "--quiet"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(listing(&dir.join("renders")), ["constant-lit.exr", "constant-lit.png"]);
    let img = read_image(&dir.join("renders/constant-lit.exr")).unwrap();
    assert_eq!((img.width, img.height, img.spp), (128, 96, Some(4)));
    assert!(img.variance.is_none(), "no variance without --variance");
    let png = image::open(dir.join("renders/constant-lit.png")).unwrap();
    assert_eq!((png.width(), png.height()), (128, 96));
    // One summary line: path, resolution, spp, seconds, rates, primitives, BVH, memory.
    let out = stdout(&o);
    let line = out.lines().last().unwrap();
    assert!(line.starts_with("renders/constant-lit.exr: 128x96 4 spp in "), "{line}");
    for part in [" Msamples/s, ", " Mrays/s, ", " primitives, BVH ", " ms, peak memory "] {
        assert!(line.contains(part), "missing `{part}` in {line}");
    }
    assert!(!line.contains("non-finite"), "{line}");
}

#[test]
fn render_writes_at_the_o_path() {
    let dir = tmp("o-path");
    let o = loft(&dir, &["render", p(&scene("constant-lit.xml")), "-o", "out/sub/x.exr", "--spp", "2", "-q"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(listing(&dir.join("out/sub")), ["x.exr", "x.png"]);
    assert!(!dir.join("renders").exists());
    assert!(stdout(&o).starts_with("out/sub/x.exr: 128x96 2 spp"), "{}", stdout(&o));
    // A non-EXR output name is refused before rendering.
    let o = loft(&dir, &["render", p(&scene("constant-lit.xml")), "-o", "x.png", "-q"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("x.png must end in .exr"), "{}", stderr(&o));
}

#[test]
fn one_and_two_threads_give_bit_identical_exrs() {
    let dir = tmp("threads");
    for t in ["1", "2"] {
        let out = format!("t{t}.exr");
        let o = loft(
            &dir,
            &[
                "render",
                p(&scene("cornell-box.xml")),
                "--spp",
                "4",
                "--threads",
                t,
                "--variance",
                "-o",
                &out,
                "-q",
            ],
        );
        assert_eq!(code(&o), 0, "{}", stderr(&o));
    }
    let (a, b) = (std::fs::read(dir.join("t1.exr")).unwrap(), std::fs::read(dir.join("t2.exr")).unwrap());
    assert!(a == b, "EXR bytes differ between --threads 1 and --threads 2");
    // And a different seed does change the image (the comparison can fail).
    let o = loft(
        &dir,
        &["render", p(&scene("cornell-box.xml")), "--spp", "4", "--seed", "9", "-o", "s9.exr", "-q"],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let (x, y) = (read_image(&dir.join("t1.exr")).unwrap(), read_image(&dir.join("s9.exr")).unwrap());
    assert_ne!(x.rgb, y.rgb);
}

#[test]
fn variance_channels_are_the_variance_of_the_mean_and_feed_the_z_test() {
    let dir = tmp("variance");
    for spp in ["16", "64"] {
        let out = format!("v{spp}.exr");
        let o = loft(
            &dir,
            &["render", p(&scene("cornell-box.xml")), "--spp", spp, "--variance", "-o", &out, "-q"],
        );
        assert_eq!(code(&o), 0, "{}", stderr(&o));
    }
    let v16 = read_image(&dir.join("v16.exr")).unwrap();
    let v64 = read_image(&dir.join("v64.exr")).unwrap();
    let mean_var = |img: &loft::output::exr_read::Image| -> f64 {
        let v = img.variance.as_ref().expect("variance.R/G/B");
        v.iter().map(|c| (c.x + c.y + c.z) as f64).sum::<f64>() / v.len() as f64
    };
    // Variance of the mean ∝ 1/spp: 4× the samples, a quarter of the variance.
    let ratio = mean_var(&v16) / mean_var(&v64);
    assert!((ratio - 4.0).abs() < 0.6, "variance ratio 16 vs 64 spp: {ratio}");

    // loft compare uses them: a 64-spp render as the reference of a
    // 16-spp one (the reference variance mode needs spp and variance).
    let o = loft(&dir, &["compare", "v16.exr", "v64.exr", "--metric", "ztest"]);
    assert_eq!(code(&o), 0, "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("Reference variance: PASS"), "{}", stdout(&o));
    // Without --variance the file cannot be a z-test reference.
    let o = loft(&dir, &["render", p(&scene("cornell-box.xml")), "--spp", "4", "-o", "nv.exr", "-q"]);
    assert_eq!(code(&o), 0);
    let o = loft(&dir, &["compare", "v16.exr", "nv.exr", "--metric", "ztest"]);
    assert_eq!(code(&o), 2);
    assert!(
        stderr(&o).contains("nv.exr: the z-test needs the reference's variance channels"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn info_describes_the_scene() {
    let o = loft(&root(), &["info", "scenes/cornell-box.xml"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let s = stdout(&o);
    for part in
        ["film        128x128", "sampler     independent", "shapes      8 (25 primitives", "emitters    1"]
    {
        assert!(s.contains(part), "missing `{part}` in\n{s}");
    }
    let o = loft(&root(), &["info", "scenes/no-such.xml"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("no-such.xml"), "{}", stderr(&o));
}

#[test]
fn export_writes_a_scene_loft_loads_back() {
    let dir = tmp("export");
    let o = loft(&dir, &["export", p(&scene("cornell-box.xml")), "--to", "mitsuba", "-o", "ex"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(stdout(&o).trim(), "wrote ex/scene.xml");
    let exported = loft::scene::load_scene(&dir.join("ex/scene.xml"), &[]).unwrap();
    let original = loft::scene::load_scene(&scene("cornell-box.xml"), &[]).unwrap();
    let prims =
        |s: &loft::scene::Scene| s.shapes.iter().map(|s| s.geometry.num_primitives()).collect::<Vec<_>>();
    assert_eq!(prims(&exported), prims(&original));
    assert_eq!(exported.bsdfs.len(), original.bsdfs.len());
    assert_eq!(exported.emitters.len(), original.emitters.len());
}

#[test]
fn compare_exits_0_when_within_1_when_exceeded() {
    let dir = tmp("compare-codes");
    let r = reference("constant-lit");
    let o = loft(&dir, &["compare", p(&r), p(&r), "--metric", "mse,relmse", "--max", "0"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(stdout(&o), "mse: 0.000000\nrelmse: 0.000000\n");
    let o = loft(&dir, &["render", p(&scene("constant-lit.xml")), "--spp", "16", "-o", "t.exr", "-q"]);
    assert_eq!(code(&o), 0);
    let o =
        loft(&dir, &["compare", "t.exr", p(&r), "--metric", "relmse", "--max", "1e-9", "--diff", "d.png"]);
    assert_eq!(code(&o), 1, "{}", stdout(&o));
    assert!(stdout(&o).contains("[FAILED]"), "{}", stdout(&o));
    let png = image::open(dir.join("d.png")).unwrap();
    assert_eq!((png.width(), png.height()), (128, 96));
    // The same render passes the z-test against the Mitsuba reference.
    let o = loft(&dir, &["compare", "t.exr", p(&r), "--metric", "ztest,mean"]);
    assert_eq!(code(&o), 0, "{}", stdout(&o));
}

#[test]
fn compare_bad_input_exits_2_naming_the_file() {
    let dir = tmp("compare-bad");
    // Missing file.
    let o = loft(&dir, &["compare", "missing.exr", p(&reference("cornell-box"))]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("missing.exr: file not found"), "{}", stderr(&o));
    // Size mismatch: 128x128 against 128x96.
    let o = loft(&dir, &["compare", p(&reference("cornell-box")), p(&reference("materials"))]);
    assert_eq!(code(&o), 2);
    let e = stderr(&o);
    assert!(e.contains("cornell-box.exr: image is 128x128") && e.contains("materials.exr is 128x96"), "{e}");
    // Channel mismatch: a luminance-only EXR.
    let y = dir.join("luminance.exr");
    exr::prelude::write_rgba_file(&y, 4, 4, |_, _| (0.5f32, 0.5f32, 0.5f32, 1.0f32)).unwrap();
    let lum = dir.join("y.exr");
    {
        use exr::prelude::*;
        let ch = AnyChannel::new("Y", FlatSamples::F32(vec![0.5; 16]));
        let layer = Layer::new(
            (4, 4),
            LayerAttributes::default(),
            Encoding::UNCOMPRESSED,
            AnyChannels::sort(SmallVec::from_vec(vec![ch])),
        );
        Image::from_layer(layer).write().to_file(&lum).unwrap();
    }
    let o = loft(&dir, &["compare", "y.exr", "luminance.exr"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("y.exr: no part has the channels R, G and B (found: Y)"), "{}", stderr(&o));
    // Not an EXR at all.
    std::fs::write(dir.join("junk.exr"), b"not an exr").unwrap();
    let o = loft(&dir, &["compare", "luminance.exr", "junk.exr"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("junk.exr: not a readable EXR file"), "{}", stderr(&o));
    // Unknown metric.
    let o = loft(&dir, &["compare", "luminance.exr", "luminance.exr", "--metric", "ssim"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("ssim"), "{}", stderr(&o));
}

#[test]
fn malformed_scene_exits_2_with_file_and_line_and_writes_nothing() {
    let dir = tmp("malformed");
    let bad = dir.join("bad.xml");
    std::fs::write(
        &bad,
        "<scene version=\"3.0.0\">\n  <integrator type=\"path\">\n    <integer name=\"max_depth\" value=\"eight\"/>\n  </integrator>\n</scene>\n",
    )
    .unwrap();
    let o = loft(&dir, &["render", "bad.xml", "-o", "out.exr", "-q"]);
    assert_eq!(code(&o), 2);
    let e = stderr(&o);
    assert!(e.contains("bad.xml:3:"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(listing(&dir), ["bad.xml"], "no output or temporary file is left");
    // An unknown parameter, likewise.
    std::fs::write(&bad, "<scene version=\"3.0.0\">\n  <integrator type=\"path\">\n\n    <float name=\"bogus\" value=\"1\"/>\n  </integrator>\n</scene>\n")
        .unwrap();
    let o = loft(&dir, &["render", "bad.xml", "-q"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("bad.xml:4:"), "{}", stderr(&o));
    assert_eq!(listing(&dir), ["bad.xml"]);
}

#[test]
fn report_writes_a_page_of_existing_files_and_fails_on_a_broken_scene() {
    let dir = tmp("report");
    let (scenes, refs) = (dir.join("scenes"), dir.join("refs"));
    std::fs::create_dir_all(&scenes).unwrap();
    std::fs::create_dir_all(refs.join("mitsuba")).unwrap();
    std::fs::create_dir_all(refs.join("embree")).unwrap();
    std::fs::copy(scene("constant-lit.xml"), scenes.join("constant-lit.xml")).unwrap();
    std::fs::copy(reference("constant-lit"), refs.join("mitsuba/constant-lit.exr")).unwrap();
    // A scene whose reference has another size: reported as an error.
    std::fs::copy(scene("constant-lit.xml"), scenes.join("wrong-size.xml")).unwrap();
    std::fs::copy(reference("cornell-box"), refs.join("mitsuba/wrong-size.exr")).unwrap();
    // A scene without a reference is not part of the report.
    std::fs::copy(scene("constant-lit.xml"), scenes.join("unreferenced.xml")).unwrap();
    // An Embree reference (8-bit PPM) is shown beside it.
    let mut ppm = b"P6\n128 96\n255\n".to_vec();
    ppm.extend(std::iter::repeat_n(128u8, 128 * 96 * 3));
    std::fs::write(refs.join("embree/constant-lit.ppm"), ppm).unwrap();

    let o = loft(
        &dir,
        &["report", "out", "--spp", "64", "--scenes", p(&scenes), "--references", p(&refs), "--threads", "2"],
    );
    assert_eq!(code(&o), 1, "{}{}", stdout(&o), stderr(&o));
    let s = stdout(&o);
    assert!(s.contains("constant-lit: pass"), "{s}");
    assert!(s.contains("wrong-size: ERROR") && s.contains("is 128x128"), "{s}");
    assert!(s.contains("(1 of 2 scenes failing)") && !s.contains("unreferenced"), "{s}");

    let html = std::fs::read_to_string(dir.join("out/index.html")).unwrap();
    assert!(html.contains("<h2>constant-lit <span class=\"pass\">PASS</span>"), "{html}");
    assert!(html.contains("wrong-size <span class=\"fail\">ERROR</span>"), "{html}");
    let srcs: Vec<&str> = html.split("src=\"").skip(1).map(|t| t.split('"').next().unwrap()).collect();
    assert_eq!(
        srcs,
        [
            "constant-lit.loft.png",
            "constant-lit.mitsuba.png",
            "constant-lit.embree.png",
            "constant-lit.ztest.png",
            "constant-lit.flip.png"
        ]
    );
    for src in srcs {
        let img = image::open(dir.join("out").join(src)).unwrap_or_else(|e| panic!("{src}: {e}"));
        assert_eq!((img.width(), img.height()), (128, 96), "{src}");
    }
    // Linear 128/255 shown sRGB-encoded, as loft's previews are.
    let embree = image::open(dir.join("out/constant-lit.embree.png")).unwrap().to_rgb8();
    assert_eq!(embree.get_pixel(0, 0).0, [188, 188, 188]);
    assert!(!listing(&dir.join("out")).iter().any(|f| f.contains(".tmp")));
}

/// `--accel embree` and `--accel embree-robust` (Embree's robust mode) render
/// the image our kernel renders, up to rounding: the same triangles (the
/// sphere goes to our kernel beside Embree), integrator and sampler, so the
/// paths differ only where a hit's rounding moves a bounce.
#[cfg(feature = "embree")]
#[test]
fn embree_backends_render_our_image() {
    let dir = tmp("embree");
    for accel in ["bvh", "embree", "embree-robust"] {
        let out = format!("{accel}.exr");
        let o = loft(
            &dir,
            &["render", p(&scene("cornell-box.xml")), "--spp", "4", "--accel", accel, "-o", &out, "-q"],
        );
        assert_eq!(code(&o), 0, "{accel}: {}", stderr(&o));
    }
    let ours = read_image(&dir.join("bvh.exr")).unwrap();
    for accel in ["embree", "embree-robust"] {
        let img = read_image(&dir.join(format!("{accel}.exr"))).unwrap();
        let diff: f64 =
            ours.rgb.iter().zip(&img.rgb).map(|(a, b)| (*a - *b).abs().element_sum() as f64).sum();
        let sum: f64 = ours.rgb.iter().map(|a| a.element_sum() as f64).sum();
        eprintln!("{accel}: relative difference {:.2e}", diff / sum);
        assert!(diff / sum < 1e-4, "{accel}: relative difference {}", diff / sum);
    }
}
