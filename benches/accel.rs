//! Ray throughput and BVH build time of the accel backends on fixed
//! scenes: a 1M- and a 100k-triangle bumpy torus (`loft::accel::scenes`),
//! the creased cube (`catmark_cube_creases_mixed`) tessellated at level 5
//! and the tea set (teapot, teacup, teaspoon, 16×16 quads per Bézier
//! patch), each scaled to the torus's bounds so the same camera frames it;
//! camera (coherent, 4×4 tiles), diffuse-bounce and shadow
//! rays; 1 thread (plain loop) and 2 threads (rayon pool, chunks of 1024).
//! Each group runs every backend back to back, so their ratio is meaningful
//! on a shared machine. Throughput is in rays ("elements") per second.
//!
//! `cargo bench --bench accel` (ours vs obvhs's shipped CWBVH traversal);
//! `cargo bench --features embree --bench accel` adds Embree 3: its default
//! kernels (`embree`, `embree16`) and its robust mode (`embree-robust`,
//! `RTC_SCENE_FLAG_ROBUST`: robust traversal and the watertight Plücker
//! triangle test, our kernel's guarantees; single rays).
//! `LOFT_BENCH_SCENES=B` restricts the scenes (A = 1M, B = 100k, C = cube,
//! T = tea set, K = a 25-primitive Cornell box, for the renderer's scattered
//! rays on a tiny tree).

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use loft::accel::scenes::{bumpy_torus, ray_sets};
use loft::accel::{Accel, Backend, Primitive};
use loft::math::{Aabb, Ray, Vec3};
use loft::scene::bpt::read_bpt;
use loft::scene::cage::load_cage;
use loft::surface::subdiv::{Options, Scheme};
use loft::tessellate::TriMesh;
use loft::tessellate::patch::{Rate, tessellate_patches};
use loft::tessellate::subdiv::tessellate_cage;
use rayon::prelude::*;

fn backends() -> Vec<(&'static str, Backend)> {
    let mut b = vec![("ours", Backend::Bvh), ("obvhs", Backend::ObvhsCwbvh)];
    if cfg!(feature = "embree") {
        b.push(("embree", Backend::Embree));
        b.push(("embree-robust", Backend::EmbreeRobust));
    }
    b
}

#[derive(Clone, Copy)]
enum Query {
    Closest,
    Occluded,
}

/// Single-ray queries, or (`stream`) the stream API in chunks of 16 rays
/// (Embree: `rtcIntersect16`/`rtcOccluded16`, coherent flag for camera rays).
fn trace_1t(a: &Accel, rays: &[Ray], q: Query, stream: bool, coherent: bool) -> usize {
    match (q, stream) {
        (Query::Closest, false) => rays.iter().filter(|r| a.intersect(r).is_some()).count(),
        (Query::Occluded, false) => rays.iter().filter(|r| a.occluded(r)).count(),
        (Query::Closest, true) => {
            let mut out = [None; 16];
            let mut n = 0;
            for c in rays.chunks(16) {
                a.intersect_stream(c, coherent, &mut out[..c.len()]);
                n += out[..c.len()].iter().filter(|h| h.is_some()).count();
            }
            n
        }
        (Query::Occluded, true) => {
            let mut out = [false; 16];
            let mut n = 0;
            for c in rays.chunks(16) {
                a.occluded_stream(c, coherent, &mut out[..c.len()]);
                n += out[..c.len()].iter().filter(|&&h| h).count();
            }
            n
        }
    }
}

fn trace(
    pool: Option<&rayon::ThreadPool>,
    a: &Accel,
    rays: &[Ray],
    q: Query,
    stream: bool,
    coherent: bool,
) -> usize {
    match pool {
        None => trace_1t(a, rays, q, stream, coherent),
        Some(p) => p.install(|| rays.par_chunks(1024).map(|c| trace_1t(a, c, q, stream, coherent)).sum()),
    }
}

/// CPU time of the calling thread.
fn thread_cpu() -> Duration {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: valid pointer; CLOCK_THREAD_CPUTIME_ID exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// `LOFT_BENCH_CPU=rounds`: instead of criterion, trace every ray set on
/// one thread with all variants interleaved, `rounds` times, and print the
/// best Mrays per CPU-second of the tracing thread and the ratio to
/// Embree's single-ray API. Thread CPU time ignores time spent descheduled,
/// which wall-clock timing on a shared 2-core machine does not.
fn cpu_table(rounds: usize, which: &str) {
    println!("| scene | rays | n | {} |", VARIANT_NAMES.join(" | "));
    println!("|{}", "---|".repeat(3 + VARIANT_NAMES.len()));
    for (name, tag) in SCENES {
        if !which.contains(tag) {
            continue;
        }
        let prims = scene(tag);
        let accels: Vec<(&str, Accel)> =
            backends().into_iter().map(|(l, b)| (l, Accel::build_with(&prims, b).unwrap())).collect();
        let variants = variants(&accels);
        let native = if tag == 'C' { native_cube() } else { None };
        let sets = ray_sets(&prims, &accels[0].1, 512, 1);
        if std::env::var("LOFT_BENCH_STATS").is_ok()
            && let Some(t) = accels[0].1.tree_stats()
        {
            let (nodes, leaves, blocks) = (t.nodes, t.leaves, t.blocks);
            let (fill, sah_inner, sah_leaf) = (t.children_per_node, t.sah_inner, t.sah_leaf);
            let ms = |a: &Accel| a.build_time.as_secs_f64() * 1e3;
            eprintln!(
                "  tree {name}: {nodes} nodes ({fill:.2} children each), {leaves} leaves, {blocks} blocks; \
                 SAH inner {sah_inner:.3} + leaf {sah_leaf:.3}; build {:.0} ms (embree {:.0} ms)",
                ms(&accels[0].1),
                accels.iter().find(|a| a.0 == "embree").map_or(0.0, |a| ms(&a.1))
            );
        }
        for (set, rays, q) in [
            ("camera", &sets.camera, Query::Closest),
            ("bounce", &sets.bounce, Query::Closest),
            ("shadow", &sets.shadow, Query::Occluded),
        ] {
            let coherent = set == "camera";
            // `LOFT_BENCH_ONLY=ours16:camera` (for profiling): one variant, one ray set.
            let only = std::env::var("LOFT_BENCH_ONLY").ok();
            let only = only.as_deref().and_then(|o| o.split_once(':'));
            if only.is_some_and(|(_, s)| s != set) {
                continue;
            }
            let mut best = vec![Duration::MAX; variants.len()];
            for _ in 0..rounds {
                for (k, (label, a, stream)) in variants.iter().enumerate() {
                    if only.is_some_and(|(v, _)| v != *label) {
                        continue;
                    }
                    let t0 = thread_cpu();
                    std::hint::black_box(trace_1t(a, rays, q, *stream, coherent));
                    best[k] = best[k].min(thread_cpu() - t0);
                }
            }
            let mr = |d: Duration| rays.len() as f64 / d.as_secs_f64() / 1e6;
            let emb = variants.iter().position(|v| v.0 == "embree").map(|k| mr(best[k]));
            let cells: Vec<String> = best
                .iter()
                .map(|&d| match emb {
                    Some(e) => format!("{:.2} ({:.2}x)", mr(d), mr(d) / e),
                    None => format!("{:.2}", mr(d)),
                })
                .collect();
            println!("| {name} | {set} | {} | {} |", rays.len(), cells.join(" | "));
            if std::env::var("LOFT_BENCH_STATS").is_ok()
                && let Some([nodes, inner, leaves, blocks]) = accels[0].1.closest_stats(rays)
            {
                let n = rays.len() as f64;
                eprintln!(
                    "  stats {name} {set}: {nodes} nodes; per ray {:.2} nodes, {:.2} leaves, {:.2} blocks",
                    inner as f64 / n,
                    leaves as f64 / n,
                    blocks as f64 / n
                );
            }
            if let (Some(native), Some(e)) = (&native, emb) {
                let mut d = Duration::MAX;
                for _ in 0..rounds {
                    let t0 = thread_cpu();
                    std::hint::black_box(trace_1t(native, rays, q, false, coherent));
                    d = d.min(thread_cpu() - t0);
                }
                println!(
                    "| {name} | {set} | native embree-subdiv, rate 32: {:.2} ({:.2}x) |",
                    mr(d),
                    mr(d) / e
                );
            }
        }
    }
}

/// Scene C's cage as Embree's native subdivision geometry (rate 32), if
/// Embree is built in.
fn native_cube() -> Option<Accel> {
    use loft::accel::SubdivMesh;
    if !cfg!(feature = "embree") {
        return None;
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/subdiv/cages/catmark_cube_creases_mixed.obj");
    let cage = load_cage(&path, Scheme::Catmark).expect("bundled cage");
    // The same placement as `scene('C')`: the level-5 limit has the cage's bounds up to shrinkage,
    // so scale by the tessellation's bounds.
    let prims = scene('C');
    let tess = prims.iter().fold(Aabb::EMPTY, |b, p| b.union(p.bounds(&[])));
    let mesh = tessellate_cage(&cage, &Options::default(), 5).expect("valid cage");
    let b = Aabb::from_points(mesh.positions.iter().copied());
    let k = tess.diagonal().length() / b.diagonal().length();
    let c = 0.5 * (b.min + b.max);
    let world = loft::math::Mat4::from_scale(Vec3::splat(k)) * loft::math::Mat4::from_translation(-c);
    let m = SubdivMesh::from_cage(&cage, &Options::default().resolve(&cage.tags), world, 32.0).ok()?;
    Accel::build_scene(&[], Default::default(), &[m], Backend::EmbreeSubdiv).ok()
}

const SCENES: [(&str, char); 5] = [
    ("A_torus_1M", 'A'),
    ("B_torus_100k", 'B'),
    ("C_creased_cube_L5", 'C'),
    ("T_teaset", 'T'),
    ("K_cornell_box", 'K'),
];

/// A Cornell-box-like room in the torus's bounds: five walls (open at +z,
/// towards the camera), a small quad light under the ceiling, a box turned
/// about y and a sphere; 25 primitives. The renderer's continuation and
/// shadow rays on such a tiny tree are single rays or scattered streams.
fn cornell_box() -> Vec<Primitive> {
    let mut prims = Vec::new();
    let mut quad = |c: Vec3, u: Vec3, v: Vec3| {
        let p = [c - u - v, c + u - v, c + u + v, c - u + v];
        prims.push(Primitive::Triangle([p[0], p[1], p[2]]));
        prims.push(Primitive::Triangle([p[0], p[2], p[3]]));
    };
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    quad(-y, x, z); // floor
    quad(y, x, z); // ceiling
    quad(-z, x, y); // back
    quad(-x, y, z); // left
    quad(x, y, z); // right
    quad(0.99 * y, 0.25 * x, 0.25 * z); // light
    // A box of half-size 0.3 turned 17 degrees about y.
    let (s, c) = 17f32.to_radians().sin_cos();
    let (bx, bz) = (0.3 * Vec3::new(c, 0.0, -s), 0.3 * Vec3::new(s, 0.0, c));
    let by = 0.3 * y;
    let centre = Vec3::new(0.35, -0.7, 0.2);
    for (n, u, v) in [(bx, by, bz), (by, bx, bz), (bz, bx, by)] {
        quad(centre + n, u, v);
        quad(centre - n, u, v);
    }
    prims.push(Primitive::Sphere { center: Vec3::new(-0.4, -0.6, -0.2), radius: 0.4 });
    // Into the torus's bounds: radius 1.35 about the origin.
    let k = 1.35 / 3f32.sqrt();
    prims
        .into_iter()
        .map(|p| match p {
            Primitive::Triangle(t) => Primitive::Triangle(t.map(|q| q * k)),
            Primitive::Sphere { center, radius } => {
                Primitive::Sphere { center: center * k, radius: radius * k }
            }
            other => other,
        })
        .collect()
}

/// The triangles of scene `tag`.
fn scene(tag: char) -> Vec<Primitive> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut mesh = TriMesh::default();
    match tag {
        'A' => return bumpy_torus(1000, 500),
        'B' => return bumpy_torus(316, 158),
        'K' => return cornell_box(),
        'C' => {
            let path = root.join("tests/data/subdiv/cages/catmark_cube_creases_mixed.obj");
            let cage = load_cage(&path, Scheme::Catmark).expect("bundled cage");
            mesh = tessellate_cage(&cage, &Options::default(), 5).expect("valid cage");
        }
        _ => {
            for name in ["teapot.bpt", "teacup.bpt", "teaspoon.bpt"] {
                let patches = read_bpt(&root.join("scenes").join(name)).expect("tea set data");
                mesh.append(&tessellate_patches(&patches, &Rate::Uniform(16)));
            }
        }
    }
    // Into the torus's bounds: centred at the origin, radius 1.35.
    let b = Aabb::from_points(mesh.positions.iter().copied());
    let (c, r) = (0.5 * (b.min + b.max), 0.5 * b.diagonal().length());
    let to = |p: Vec3| (p - c) * (1.35 / r);
    mesh.indices.iter().map(|t| Primitive::Triangle(t.map(|i| to(mesh.positions[i as usize])))).collect()
}
const VARIANT_NAMES: [&str; 6] = ["ours", "ours16", "obvhs", "embree", "embree-robust", "embree16"];

/// (label, accel, stream API): every backend's single-ray queries, plus the
/// 16-ray stream API of ours and Embree.
fn variants<'a>(accels: &'a [(&'static str, Accel)]) -> Vec<(&'static str, &'a Accel, bool)> {
    let mut v: Vec<(&str, &Accel, bool)> = accels.iter().map(|(l, a)| (*l, a, false)).collect();
    v.insert(1, ("ours16", &accels[0].1, true));
    if let Some((_, e)) = accels.iter().find(|(l, _)| *l == "embree") {
        v.push(("embree16", e, true));
    }
    v
}

fn main() {
    let which = std::env::var("LOFT_BENCH_SCENES").unwrap_or_else(|_| "ABCTK".into());
    if let Some(rounds) = std::env::var("LOFT_BENCH_CPU").ok().and_then(|r| r.parse().ok()) {
        cpu_table(rounds, &which);
        return;
    }
    let mut c = Criterion::default()
        .configure_from_args()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let pool2 = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let pool1 = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    for (name, tag) in SCENES {
        if !which.contains(tag) {
            continue;
        }
        let prims: Vec<Primitive> = scene(tag);

        // Build time, in 1- and 2-thread pools.
        let mut g = c.benchmark_group(format!("build/{name}"));
        g.sample_size(10).measurement_time(Duration::from_secs(5));
        for (label, backend) in backends() {
            for (threads, pool) in [(1, &pool1), (2, &pool2)] {
                g.bench_function(BenchmarkId::new(label, format!("{threads}T")), |b| {
                    b.iter(|| pool.install(|| Accel::build_with(&prims, backend).unwrap()))
                });
            }
        }
        g.finish();

        let accels: Vec<(&str, Accel)> =
            backends().into_iter().map(|(l, b)| (l, Accel::build_with(&prims, b).unwrap())).collect();
        let variants = variants(&accels);
        let sets = ray_sets(&prims, &accels[0].1, 512, 1);
        for (set, rays, q) in [
            ("camera", &sets.camera, Query::Closest),
            ("bounce", &sets.bounce, Query::Closest),
            ("shadow", &sets.shadow, Query::Occluded),
        ] {
            // Sanity: every backend sees the same number of hits.
            let coherent = set == "camera";
            let counts: Vec<usize> =
                variants.iter().map(|(_, a, st)| trace(None, a, rays, q, *st, coherent)).collect();
            eprintln!("{name} {set}: {} rays, hits per backend {counts:?}", rays.len());
            for threads in [1, 2] {
                let mut g = c.benchmark_group(format!("{set}/{name}/{threads}T"));
                g.throughput(Throughput::Elements(rays.len() as u64));
                for (label, a, stream) in &variants {
                    let pool = (threads == 2).then_some(&pool2);
                    g.bench_function(*label, |b| b.iter(|| trace(pool, a, rays, q, *stream, coherent)));
                }
                g.finish();
            }
        }
    }
    c.final_summary();
}
