//! The unidirectional path tracer with next-event estimation and multiple
//! importance sampling (power heuristic; Veach 1997 §9.2), with the depth,
//! Russian-roulette and emitter-visibility semantics of Mitsuba 3's `path`
//! integrator. Tiles are rendered in parallel with rayon and merged in a
//! fixed order, and every sample's random numbers depend only on
//! (seed, pixel, sample index), so images are identical for any thread count.
//!
//! Within a tile, each pass is traced as a wavefront (Laine, Karras & Aila
//! 2013, "Megakernels considered harmful"): the pass's paths advance one
//! vertex per step, with camera rays, shading, shadow rays and continuation
//! rays each in a loop of its own over the live paths (`trace_batch`).

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::accel::Hit;
use crate::accel::traverse::has_avx2;
use crate::math::{Ray, Vec2, Vec3};
use crate::render::IntegratorSettings;
use crate::render::bsdf::Bsdf;
use crate::render::camera::{Camera, RayGenerator};
use crate::render::film::{Film, FilmSettings, Layer, PixelFormat, Rfilter};
use crate::render::sampler::{Sampler, Sampler8};
use crate::render::texture::Texture;
use crate::render::world::{EmitterSample, SurfaceInteraction, World};

mod diffuse_lanes;
use diffuse_lanes::{DiffuseLanes, LANES, SampleLanes, ShadowLanes, lane_ray, sample8, shadow8};

/// Which extra layers to write.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Aovs {
    pub albedo: bool,
    pub normal: bool,
    pub depth: bool,
    /// Per-pixel variance of the mean radiance (`variance.R/G/B`).
    pub variance: bool,
}

/// What to render.
#[derive(Clone, Copy, Debug)]
pub struct RenderJob<'a> {
    pub camera: &'a Camera,
    pub film: &'a FilmSettings,
    pub integrator: &'a IntegratorSettings,
    pub spp: u32,
    pub seed: u64,
    pub aovs: Aovs,
}

/// Counters reported in the summary line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderStats {
    pub samples: u64,
    pub rays: u64,
    /// Samples whose radiance was NaN or infinite (dropped).
    pub nonfinite: u64,
}

/// Tile edge in pixels.
pub const TILE: u32 = 16;

/// Relative offset for rays leaving a surface.
const RAY_EPSILON: f32 = 1e-4;

fn mis_weight(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    let w = a2 / (a2 + b2);
    if w.is_finite() { w } else { 0.0 }
}

/// A ray from surface point `si` along `d`, offset along the geometric
/// normal to the side `d` leaves on.
pub(crate) fn spawn_ray(si: &SurfaceInteraction, d: Vec3, dist: f32) -> Ray {
    let scale = RAY_EPSILON * (1.0 + si.p.abs().max_element());
    let offset = if si.ng.dot(d) >= 0.0 { si.ng * scale } else { -si.ng * scale };
    let o = si.p + offset;
    let tmax = if dist.is_finite() { (dist - 2.0 * scale).max(0.0) } else { f32::INFINITY };
    Ray::new(o, d, 0.0, tmax)
}

/// First-hit data for AOVs.
#[derive(Clone, Copy, Debug, Default)]
struct FirstHit {
    albedo: Vec3,
    normal: Vec3,
    depth: f32,
}

/// One sample's path while its batch is in flight ([`trace_batch`]).
#[derive(Clone, Debug)]
struct Path {
    smp: Sampler,
    /// The ray to trace next and the direction it was built from (before
    /// [`Ray::new`] turns `-0.0` into `+0.0`, as the emitter lookups saw it).
    ray: Ray,
    d: Vec3,
    l: Vec3,
    throughput: Vec3,
    /// Radiance scaling by refraction, undone for Russian roulette.
    eta: f32,
    depth: u32,
    /// The vertex `ray` leaves from and the BSDF sample that chose `ray`,
    /// for the MIS weight of an emitter it hits.
    prev_p: Vec3,
    prev_pdf: f32,
    prev_delta: bool,
    /// The vertex to shade next (meaningful while the path is in
    /// `Batch::active`; written in place by the hit loops).
    si: SurfaceInteraction,
}

/// A placeholder for [`Path::si`] before the camera ray's hit.
const NO_INTERACTION: SurfaceInteraction = SurfaceInteraction {
    p: Vec3::ZERO,
    t: 0.0,
    ng: Vec3::ZERO,
    frame: crate::math::Frame { s: Vec3::X, t: Vec3::Y, n: Vec3::Z },
    uv: Vec2::ZERO,
    shape: 0,
    hit: Hit { t: 0.0, prim: 0, uv: Vec2::ZERO },
};

/// A path before its camera ray ([`render_tile`] writes every field but
/// `si` before tracing it).
const PATH0: Path = Path {
    smp: Sampler::ZERO,
    ray: Ray { o: Vec3::ZERO, d: Vec3::Z, tmin: 0.0, tmax: 0.0 },
    d: Vec3::Z,
    l: Vec3::ZERO,
    throughput: Vec3::ONE,
    eta: 1.0,
    depth: 0,
    prev_p: Vec3::ZERO,
    prev_pdf: 0.0,
    prev_delta: false,
    si: NO_INTERACTION,
};

/// What one sample returns: radiance, alpha and first-hit data.
#[derive(Clone, Copy, Debug, Default)]
struct SampleResult {
    l: Vec3,
    alpha: f32,
    first: FirstHit,
}

/// A vertex being shaded: its path, its BSDF, the direction toward the
/// previous vertex in the shading frame, and its random numbers.
#[derive(Clone, Copy, Debug, Default)]
struct Shade {
    path: u32,
    bsdf: u32,
    wo: Vec3,
    u: [f32; 6],
}

/// Reusable buffers of [`trace_batch`]. Each is grown once to the batch
/// size and then written by index with a count per step (no `Vec::push`:
/// its length and capacity go through memory on every call; measured 11
/// pushes per vertex, ~3.8% of the instructions, before).
#[derive(Default)]
struct Batch {
    paths: Vec<Path>,
    rays: Vec<Ray>,
    hits: Vec<Option<Hit>>,
    /// Indices of paths with a vertex to shade.
    active: Vec<u32>,
    /// The vertices shaded this step and their random numbers.
    shade: Vec<Shade>,
    /// The vertices (indices into `shade`) that sample an emitter, their
    /// points, random numbers and samples.
    emit: Vec<u32>,
    emit_p: Vec<Vec3>,
    emit_u1: Vec<f32>,
    emit_u2: Vec<Vec2>,
    emit_es: Vec<Option<EmitterSample>>,
    /// Indices of paths with a continuation ray, and their rays.
    next: Vec<u32>,
    /// Shadow rays: path, ray, and the contribution if unoccluded.
    shadow_paths: Vec<u32>,
    shadow_rays: Vec<Ray>,
    shadow_values: Vec<Vec3>,
    shadow_blocked: Vec<bool>,
    /// Continuation rays of `next`, and their hits.
    next_rays: Vec<Ray>,
    next_hits: Vec<Option<Hit>>,
    /// Per shape the reflectance of its BSDF if that is diffuse with a
    /// constant one and the 8-lane blocks are on (built once per render,
    /// [`diffuse_rhos`]). Per shape, not per BSDF: the shading loop then
    /// reaches it from the hit's shape in one load, not through the
    /// shape's BSDF index (81.17 -> 80.97 M instructions on the 32²
    /// callgrind run).
    diffuse_rho: Vec<Option<Vec3>>,
    /// The vertices shaded this step whose BSDF is such a diffuse one, in
    /// blocks of 8 lanes ([`diffuse_lanes`]), with their emitter samples.
    diffuse: Vec<DiffuseLanes>,
}

/// [`Batch::diffuse_rho`] of `world`: all `None` without `lanes` (every
/// vertex then takes the one-vertex loops, for the test that the 8-lane
/// blocks give their bits).
fn diffuse_rhos(world: &World, lanes: bool) -> Vec<Option<Vec3>> {
    world
        .shapes
        .iter()
        .map(|shape| match &world.bsdfs[shape.bsdf as usize] {
            Bsdf::Diffuse { reflectance: Texture::Constant(rho) } if lanes => Some(*rho),
            _ => None,
        })
        .collect()
}

/// The first `n` elements of `v`, grown with `fill` if shorter (never
/// shrunk, so a thread's buffers are allocated and filled once).
fn slots<T: Clone>(v: &mut Vec<T>, n: usize, fill: T) -> &mut [T] {
    if v.len() < n {
        v.resize(n, fill);
    }
    &mut v[..n]
}

/// Traces the camera rays `batch.rays` (one per path, samplers in
/// `batch.paths`) to the end as a wavefront: all paths advance one vertex
/// per step. Camera rays go to the accel as packets (`coherent` streams,
/// so order them in small screen blocks); shading runs in a loop over the
/// live paths, shadow rays in a loop of their own, and dead paths drop out
/// of the active list. Per path, the random numbers, their order and every
/// arithmetic step are those of a path traced alone (Mitsuba's `path`
/// integrator: emitter sampling with MIS, BSDF sampling, Russian roulette
/// past `rr_depth`), so the result does not depend on the batch. The
/// first hit's albedo is evaluated only with `albedo_aov`.
#[inline(always)]
fn trace_batch(
    world: &World,
    s: &IntegratorSettings,
    albedo_aov: bool,
    batch: &mut Batch,
    out: &mut Vec<SampleResult>,
    rays: &mut u64,
) {
    let n = batch.paths.len();
    out.clear();
    out.resize(
        n,
        SampleResult { first: FirstHit { depth: f32::INFINITY, ..Default::default() }, ..Default::default() },
    );
    let max_depth = if s.max_depth < 0 { u32::MAX } else { s.max_depth as u32 };
    if max_depth == 0 {
        return;
    }
    let Batch {
        paths,
        rays: camera_rays,
        hits,
        active,
        shade,
        emit,
        emit_p,
        emit_u1,
        emit_u2,
        emit_es,
        next,
        shadow_paths,
        shadow_rays,
        shadow_values,
        shadow_blocked,
        next_rays,
        next_hits,
        diffuse_rho,
        diffuse,
    } = batch;
    // Slices, not the `Vec`s: indexing a `&mut Vec` reloads its pointer
    // and length from memory on every access (the path and result records
    // are written in between), ~3 instructions per `paths[j]`.
    let (paths, out) = (&mut paths[..], &mut out[..]);
    // Every per-step list holds at most one entry per path.
    let ray0 = Ray::new(Vec3::ZERO, Vec3::Z, 0.0, 0.0);
    let active = slots(active, n, 0);
    let shade = slots(shade, n, Shade::default());
    let emit = slots(emit, n, 0);
    let emit_p = slots(emit_p, n, Vec3::ZERO);
    let emit_u1 = slots(emit_u1, n, 0.0);
    let emit_u2 = slots(emit_u2, n, Vec2::ZERO);
    let emit_es = slots(emit_es, n, None);
    let next = slots(next, n, 0);
    let shadow_paths = slots(shadow_paths, n, 0);
    let shadow_rays = slots(shadow_rays, n, ray0);
    let shadow_values = slots(shadow_values, n, Vec3::ZERO);
    let shadow_blocked = slots(shadow_blocked, n, false);
    let next_rays = slots(next_rays, n, ray0);
    let next_hits = slots(next_hits, n, None);
    let diffuse = slots(diffuse, n.div_ceil(LANES), DiffuseLanes::default());
    let diffuse_rho = &diffuse_rho[..];
    debug_assert_eq!(diffuse_rho.len(), world.shapes.len());

    // Camera rays
    *rays += n as u64;
    let hits = slots(hits, n, None);
    world.accel.intersect_stream(camera_rays, true, hits);
    let mut num_active = 0;
    for (j, path) in paths.iter_mut().enumerate() {
        let ray = path.ray;
        let res = &mut out[j];
        path.depth = 1;
        let Some(h) = &hits[j] else {
            res.alpha = if !world.infinite.is_empty() { 1.0 } else { 0.0 };
            // A directly visible environment.
            if !s.hide_emitters {
                path.l += world.environment(ray.d);
            }
            continue;
        };
        world.shading_interaction(&ray, h, &mut path.si);
        let si = &path.si;
        res.alpha = 1.0;
        // A directly visible emitter.
        if !s.hide_emitters {
            path.l += world.emitted(si, -ray.d);
        }
        let albedo = if albedo_aov {
            world.bsdfs[world.shapes[si.shape as usize].bsdf as usize].albedo(si.uv)
        } else {
            Vec3::ZERO
        };
        // Field by field: a `FirstHit` built whole went through a stack
        // temporary whose 8- and 16-byte copies missed store forwarding
        // (~2.7% of the tile code's cpu-clock samples).
        res.first.albedo = albedo;
        res.first.normal = si.frame.n;
        res.first.depth = si.t;
        active[num_active] = j as u32;
        num_active += 1;
    }

    while num_active > 0 {
        // Shading, in short loops over the live vertices so that the
        // latency chains (sqrt, division) of neighbouring paths overlap.
        // Vertices to shade, their random numbers (drawn in the order a
        // path traced alone draws them: emitter 1d + 2d, then BSDF 1d +
        // 2d, also for delta BSDFs) and their BSDFs. Constant diffuse
        // BSDFs go to the 8-lane blocks of `diffuse`, the others to `shade`.
        let mut num_shade = 0;
        let mut num_diffuse = 0;
        // The diffuse vertices are gathered into their block's lanes as
        // they are found (sampler, the previous ray's direction, the vertex
        // and throughput), so every path record is read once here (this
        // loop and the next: 8.03 -> 7.27 M instructions on the 32²
        // callgrind run, against a second gathering pass over the blocks;
        // drawing each block's numbers inside this loop instead kept the
        // samplers in memory and took 3x the instructions of the draws).
        for &j in &active[..num_active] {
            let path = &mut paths[j as usize];
            let si = &path.si;
            if path.depth >= max_depth {
                continue;
            }
            if let Some(rho) = diffuse_rho[si.shape as usize] {
                let (lanes, i) = (&mut diffuse[num_diffuse / LANES], num_diffuse % LANES);
                lanes.path[i] = j;
                for (a, r) in rho.to_array().into_iter().enumerate() {
                    lanes.rho[a][i] = r;
                }
                lanes.smp.set(i, &path.smp);
                for (a, x) in path.ray.d.to_array().into_iter().enumerate() {
                    lanes.prev_d[a][i] = x;
                }
                lanes.set(i, si, path.throughput);
                num_diffuse += 1;
                continue;
            }
            let bsdf = world.shapes[si.shape as usize].bsdf;
            let smp = &mut path.smp;
            let u =
                [smp.next_1d(), smp.next_1d(), smp.next_1d(), smp.next_1d(), smp.next_1d(), smp.next_1d()];
            let wo = si.frame.to_local(-path.ray.d.normalize());
            shade[num_shade] = Shade { path: j, bsdf, wo, u };
            num_shade += 1;
        }
        // The diffuse blocks' random numbers (lane-wise samplers; lanes
        // past a block's count hold stale data, whose results are not
        // used), wo.z (the diffuse BSDF reads no other part of wo) and
        // emitter samples. The samples are made and kept lane-wise, as the
        // shadow step reads them: through one-sample-per-path buffers
        // (`World::sample_emitters`) the points and numbers were scattered
        // and gathered again and the samples transposed and gathered back
        // (84.02 -> 81.17 M instructions on the 32² callgrind run).
        for (k, lanes) in diffuse[..num_diffuse.div_ceil(LANES)].iter_mut().enumerate() {
            let c = (num_diffuse - LANES * k).min(LANES);
            let mut smp = lanes.smp;
            let u =
                [smp.next_1d(), smp.next_1d(), smp.next_1d(), smp.next_1d(), smp.next_1d(), smp.next_1d()];
            lanes.set_wo_z();
            lanes.u = [u[4], u[5]];
            for i in 0..c {
                paths[lanes.path[i] as usize].smp = smp.get(i);
            }
            world.sample_emitters8(&lanes.p, &u[0], &[u[1], u[2]], c, &mut lanes.es);
        }
        let shade = &shade[..num_shade];
        let diffuse = &diffuse[..num_diffuse.div_ceil(LANES)];

        // Emitter sampling at the vertices with a non-delta BSDF (each
        // entry is written, and kept only if the BSDF is not delta)
        let mut num_emit = 0;
        for (k, v) in shade.iter().enumerate() {
            emit[num_emit] = k as u32;
            emit_p[num_emit] = paths[v.path as usize].si.p;
            emit_u1[num_emit] = v.u[0];
            emit_u2[num_emit] = Vec2::new(v.u[1], v.u[2]);
            num_emit += !world.bsdfs[v.bsdf as usize].is_delta() as usize;
        }
        let emit_es = &mut emit_es[..num_emit];
        world.sample_emitters(&emit_p[..num_emit], &emit_u1[..num_emit], &emit_u2[..num_emit], emit_es);

        // Shadow rays toward the sampled emitter points, MIS-weighted
        let mut num_shadow = 0;
        for (&k, es) in emit[..num_emit].iter().zip(emit_es.iter()) {
            let v = &shade[k as usize];
            let path = &paths[v.path as usize];
            let Some(es) = es else { continue };
            let si = &path.si;
            let bsdf = &world.bsdfs[v.bsdf as usize];
            let wi = si.frame.to_local(es.wi);
            // MIS only for non-delta emitters; the pdf comes with f then.
            let (f, pdf) =
                if es.delta { (bsdf.eval(v.wo, wi, si.uv), 0.0) } else { bsdf.eval_pdf(v.wo, wi, si.uv) };
            if f != Vec3::ZERO {
                let w = if es.delta { 1.0 } else { mis_weight(es.pdf, pdf) };
                shadow_paths[num_shadow] = v.path;
                shadow_rays[num_shadow] = spawn_ray(si, es.wi, es.dist);
                shadow_values[num_shadow] = path.throughput * f * es.weight * w;
                num_shadow += 1;
            }
        }
        // The same for the constant diffuse vertices, 8 lanes at a time;
        // every lane's entry is written, and kept if it has a shadow ray.
        let mut lanes = ShadowLanes::default();
        for (k, lanes_in) in diffuse.iter().enumerate() {
            shadow8(lanes_in, &lanes_in.es, &mut lanes);
            for i in 0..(num_diffuse - LANES * k).min(LANES) {
                shadow_paths[num_shadow] = lanes_in.path[i];
                shadow_rays[num_shadow] = lane_ray(&lanes.o, &lanes_in.es.wi, lanes.tmax[i], i).0;
                let v = &lanes.value;
                shadow_values[num_shadow] = Vec3::new(v[0][i], v[1][i], v[2][i]);
                num_shadow += lanes.keep[i] as usize;
            }
        }

        // BSDF sampling
        let mut num_next = 0;
        for v in shade {
            let path = &mut paths[v.path as usize];
            let si = &path.si;
            let bsdf = &world.bsdfs[v.bsdf as usize];
            let Some(bs) = bsdf.sample(v.wo, si.uv, v.u[3], Vec2::new(v.u[4], v.u[5])) else { continue };
            path.throughput *= bs.weight;
            path.eta *= bsdf.eta_crossed(v.wo, bs.wi);
            if path.throughput.max_element() <= 0.0 || !path.throughput.is_finite() {
                continue;
            }
            let d = si.frame.to_world(bs.wi);
            let ray = spawn_ray(si, d, f32::INFINITY);
            let p = si.p;
            path.d = d;
            path.ray = ray;
            path.prev_p = p;
            path.prev_pdf = bs.pdf;
            path.prev_delta = bs.delta;
            next[num_next] = v.path;
            next_rays[num_next] = ray;
            num_next += 1;
        }
        // The same for the constant diffuse vertices, 8 lanes at a time.
        let mut lanes = SampleLanes::default();
        for (k, lanes_in) in diffuse.iter().enumerate() {
            sample8(lanes_in, &mut lanes);
            for i in 0..(num_diffuse - LANES * k).min(LANES) {
                if !lanes.sampled[i] {
                    continue;
                }
                let path = &mut paths[lanes_in.path[i] as usize];
                let t = &lanes.throughput;
                path.throughput = Vec3::new(t[0][i], t[1][i], t[2][i]);
                if !lanes.alive[i] {
                    continue;
                }
                let (ray, d) = lane_ray(&lanes.o, &lanes.d, f32::INFINITY, i);
                let p = &lanes_in.p;
                path.d = d;
                path.ray = ray;
                path.prev_p = Vec3::new(p[0][i], p[1][i], p[2][i]);
                path.prev_pdf = lanes.pdf[i];
                path.prev_delta = false;
                next[num_next] = lanes_in.path[i];
                next_rays[num_next] = ray;
                num_next += 1;
            }
        }

        // Shadow rays
        let m = num_shadow;
        *rays += m as u64;
        world.accel.occluded_stream(&shadow_rays[..m], false, &mut shadow_blocked[..m]);
        for ((&j, &value), &blocked) in
            shadow_paths[..m].iter().zip(&shadow_values[..m]).zip(&shadow_blocked[..m])
        {
            if !blocked {
                paths[j as usize].l += value;
            }
        }

        // Continuation rays: emitters they hit (MIS), then Russian roulette.
        // (Measured negative: this loop in 8-lane blocks for flat-mesh hits,
        // same bits, took +7.4% instructions (96.9 -> 104.1 M on the 32²
        // callgrind run) and 0.80-0.87x samples/s: gathering ~40 values per
        // hit from `Path` into lanes and back costs more than the ~26 lane
        // instructions per hit save. It needs the path state in SoA first.)
        let m = num_next;
        *rays += m as u64;
        world.accel.intersect_stream(&next_rays[..m], false, &mut next_hits[..m]);
        num_active = 0;
        for (&j, hit) in next[..m].iter().zip(next_hits[..m].iter()) {
            let path = &mut paths[j as usize];
            let d = path.d;
            // The new vertex replaces the one shaded (its point is in
            // `prev_p`); a path that ends here leaves `active`.
            let hit = hit.as_ref();
            if let Some(h) = hit {
                world.shading_interaction(&path.ray, h, &mut path.si);
            }
            // Only hits on emitters and escapes with infinite emitters can
            // add anything (testing that first skips the zero radiance's
            // lookup and compare on every other hit: this loop went 7.70 ->
            // 6.76 M instructions on the 32² callgrind run).
            let emits = match hit {
                Some(_) => world.is_emitter(&path.si),
                None => !world.infinite.is_empty(),
            };
            let le = match hit {
                _ if !emits => Vec3::ZERO,
                Some(_) => world.emitted(&path.si, -d),
                None => world.environment(d),
            };
            if emits && le != Vec3::ZERO {
                let w = if path.prev_delta {
                    1.0
                } else {
                    let pdf_light = match hit {
                        Some(_) => world.pdf_emitter_area(path.prev_p, &path.si),
                        None => world.pdf_environment(d),
                    };
                    mis_weight(path.prev_pdf, pdf_light)
                };
                path.l += path.throughput * le * w;
            }
            if hit.is_none() {
                continue;
            }
            path.depth += 1;
            // Russian roulette (Mitsuba: past rr_depth, q = min(max throughput · eta², 0.95)).
            if path.depth as i64 > s.rr_depth as i64 {
                let q = (path.throughput.max_element() * path.eta * path.eta).min(0.95);
                if path.smp.next_1d() >= q {
                    continue;
                }
                path.throughput /= q;
            }
            active[num_active] = j;
            num_active += 1;
        }
    }
    for (res, path) in out.iter_mut().zip(paths.iter()) {
        res.l = path.l;
    }
}

/// Filter weight at offset `x` pixels from a pixel centre, and the radius.
fn filter_radius(f: &Rfilter) -> f32 {
    match *f {
        Rfilter::Box => 0.5,
        Rfilter::Gaussian { stddev } => 4.0 * stddev,
        Rfilter::Tent { radius } => radius,
    }
}

fn filter_eval(f: &Rfilter, x: f32) -> f32 {
    match *f {
        Rfilter::Box => {
            if x.abs() <= 0.5 {
                1.0
            } else {
                0.0
            }
        }
        Rfilter::Gaussian { stddev } => {
            // Mitsuba: exp(-x²/2σ²) - exp(-r²/2σ²), zero past r = 4σ.
            let r = 4.0 * stddev;
            let a = 1.0 / (2.0 * stddev * stddev);
            ((-a * x * x).exp() - (-a * r * r).exp()).max(0.0)
        }
        Rfilter::Tent { radius } => (1.0 - x.abs() / radius).max(0.0),
    }
}

/// Accumulation buffers of one tile, padded by the filter radius. Aligned
/// to 128 bytes (two cache lines) so that the counters of tiles rendered
/// at once on two threads never share a line.
#[repr(align(128))]
struct TileAcc {
    /// The tile's own pixels.
    px0: u32,
    py0: u32,
    px1: u32,
    py1: u32,
    /// The padded buffer's origin and size.
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
    rgb: Vec<Vec3>,
    alpha: Vec<f32>,
    weight: Vec<f32>,
    /// Per-pixel (own samples only): sum, sum of squares, count; albedo, normal, depth sums.
    own_sum: Vec<Vec3>,
    own_sq: Vec<Vec3>,
    own_n: Vec<u32>,
    albedo: Vec<Vec3>,
    normal: Vec<Vec3>,
    depth: Vec<f32>,
    stats: RenderStats,
    /// Passes accumulated so far ([`run_passes`]).
    passes: u32,
}

/// Receives the image so far at a checkpoint.
pub type CheckpointFn<'a> = dyn Fn(&Film) + Sync + 'a;

/// How a render reports progress and can be stopped early.
pub struct RenderControl<'a> {
    /// Called after each (tile, pass) with the number of samples it took.
    pub progress: &'a (dyn Fn(u64) + Sync),
    /// Set (e.g. by a SIGINT handler) to stop after the current pass.
    pub cancel: &'a AtomicBool,
    /// Called with the image so far every `checkpoint_every` (if set).
    pub checkpoint: Option<(Duration, &'a CheckpointFn<'a>)>,
}

impl RenderControl<'_> {
    /// No progress, no cancellation, no checkpoints.
    pub fn none() -> RenderControl<'static> {
        static NEVER: AtomicBool = AtomicBool::new(false);
        RenderControl { progress: &|_| {}, cancel: &NEVER, checkpoint: None }
    }
}

/// Samples per pixel in pass `k` of a render of `spp` samples. Passes are
/// a pure function of `spp`, so the accumulation order (and thus every
/// bit of the image) does not depend on threads or timing.
fn pass_ranges(spp: u32) -> Vec<(u32, u32)> {
    let per = spp.div_ceil(16).max(1);
    (0..spp).step_by(per as usize).map(|s| (s, (s + per).min(spp))).collect()
}

/// Renders the image progressively in passes over all tiles. Stops early
/// (after a whole pass) when `control.cancel` is set; the film's `spp`
/// says how many samples per pixel it holds.
pub fn render(world: &World, job: &RenderJob, control: &RenderControl) -> (Film, RenderStats) {
    render_on(world, job, control, has_avx2(), true)
}

/// [`render`] with the tile code's AVX2 copy (`avx2`, which the CPU must
/// have) or the portable one, and with the 8-lane shading of constant
/// diffuse vertices (`lanes`) or without; all give the same bits.
fn render_on(
    world: &World,
    job: &RenderJob,
    control: &RenderControl,
    avx2: bool,
    lanes: bool,
) -> (Film, RenderStats) {
    let (width, height) = (job.film.width, job.film.height);
    let generator = job.camera.ray_generator(width, height);
    let tiles_x = width.div_ceil(TILE);
    let tiles_y = height.div_ceil(TILE);
    let radius = filter_radius(&job.film.rfilter);
    let pad = (radius - 0.5).ceil().max(0.0) as i64;
    let mut tiles: Vec<TileAcc> = (0..tiles_y)
        .flat_map(|ty| (0..tiles_x).map(move |tx| (tx, ty)))
        .map(|(tx, ty)| TileAcc::new(job, tx, ty, pad))
        .collect();
    // Per worker, for the whole render: `for_each_init` would build them
    // per rayon job (about twice per pass and thread), regrowing every
    // batch buffer (~0.4 MB) by reallocation and copies each time.
    let diffuse_rho = diffuse_rhos(world, lanes);
    let mut scratch: Vec<TileScratch> = (0..rayon::current_num_threads().max(1))
        .map(|_| {
            let batch = Batch { diffuse_rho: diffuse_rho.clone(), ..Default::default() };
            TileScratch { batch, ..Default::default() }
        })
        .collect();
    let passes = pass_ranges(job.spp);
    let mut passes_done = 0;
    let mut last_checkpoint = Instant::now();
    // Runs of passes without a barrier between them: a run ends at the
    // first pass boundary where the render is cancelled or a checkpoint is
    // due, and every tile has then taken the same passes.
    while passes_done < passes.len() {
        let done = run_passes(
            &mut tiles,
            &mut scratch,
            &passes[passes_done..],
            control,
            &|| control.checkpoint.is_some_and(|(every, _)| last_checkpoint.elapsed() >= every),
            &|scratch, acc, (s0, s1)| {
                let tile = Tile { world, job, generator: &generator, s0, s1 };
                render_tile_dispatch(avx2, &tile, acc, scratch);
            },
        );
        passes_done += done;
        if done == 0 || control.cancel.load(Ordering::Relaxed) {
            break;
        }
        if let Some((every, write)) = control.checkpoint
            && last_checkpoint.elapsed() >= every
            && passes_done < passes.len()
        {
            write(&assemble(&tiles, job, passes[passes_done - 1].1).0);
            last_checkpoint = Instant::now();
        }
    }
    let spp_done = if passes_done > 0 { passes[passes_done - 1].1 } else { 0 };
    assemble(&tiles, job, spp_done)
}

/// Renders samples `s0..s1` of a tile into its buffers ([`run_passes`]).
type RenderJobFn<'a> = dyn Fn(&mut TileScratch, &mut TileAcc, (u32, u32)) + Sync + 'a;

/// Renders `passes` (sample ranges, in order) of every tile on all the
/// pool's threads, one worker with its own buffers per thread, and returns
/// how many passes every tile took. Jobs (pass, tile) are handed out in
/// pass-major order from one counter, with no barrier between passes: a
/// thread that finishes its last tile of a pass goes on to the next pass
/// instead of waiting for the others (16 barriers per render before, each
/// idling one thread for the rest of the other's last tile, and for a whole
/// time slice when the other is descheduled on a loaded machine). A tile's
/// passes still run one after another in order (a job whose tile has not
/// finished its previous pass waits for it), so every tile accumulates the
/// same samples in the same order as with barriers: same bits.
///
/// New passes stop being handed out at the first pass boundary where
/// `control.cancel` is set or (past the first pass) `pause()` is true; the
/// pass in flight is finished, so every tile holds whole passes.
fn run_passes(
    tiles: &mut [TileAcc],
    scratch: &mut [TileScratch],
    passes: &[(u32, u32)],
    control: &RenderControl,
    pause: &(dyn Fn() -> bool + Sync),
    render_job: &RenderJobFn,
) -> usize {
    let num_tiles = tiles.len();
    let num_jobs = passes.len() * num_tiles;
    if num_tiles == 0 {
        return if control.cancel.load(Ordering::Relaxed) { 0 } else { passes.len() };
    }
    let first = tiles.iter().map(|t| t.passes).min().unwrap_or(0);
    debug_assert!(tiles.iter().all(|t| t.passes == first), "tiles start at one pass");
    let cells: Vec<Mutex<&mut TileAcc>> = tiles.iter_mut().map(Mutex::new).collect();
    let next_job = AtomicUsize::new(0);
    // The next job, or `None` at the end or at a boundary where we stop.
    let claim = || {
        let mut i = next_job.load(Ordering::Relaxed);
        loop {
            if i == num_jobs
                || (i.is_multiple_of(num_tiles)
                    && (control.cancel.load(Ordering::Relaxed) || (i > 0 && pause())))
            {
                return None;
            }
            match next_job.compare_exchange_weak(i, i + 1, Ordering::Relaxed, Ordering::Relaxed) {
                Ok(_) => return Some(i),
                Err(now) => i = now,
            }
        }
    };
    scratch.par_iter_mut().for_each(|scratch| {
        while let Some(i) = claim() {
            let (pass, t) = (i / num_tiles, i % num_tiles);
            // The tile's previous pass may still be running on another
            // thread (only if this one went through all other tiles since).
            let mut acc = loop {
                let acc = cells[t].lock().unwrap_or_else(|e| e.into_inner());
                if acc.passes == first + pass as u32 {
                    break acc;
                }
                drop(acc);
                std::thread::yield_now();
            };
            let range = passes[pass];
            render_job(scratch, &mut acc, range);
            acc.passes += 1;
            let pixels = (acc.px1 - acc.px0) * (acc.py1 - acc.py0);
            drop(acc);
            (control.progress)((pixels * (range.1 - range.0)) as u64);
        }
    });
    let claimed = next_job.load(Ordering::Relaxed);
    debug_assert!(claimed.is_multiple_of(num_tiles) || claimed == num_jobs);
    claimed / num_tiles
}

/// Merges tile buffers in tile order (deterministic) into a film.
fn assemble(tiles: &[TileAcc], job: &RenderJob, spp: u32) -> (Film, RenderStats) {
    let (width, height) = (job.film.width, job.film.height);
    let n = (width * height) as usize;
    let mut rgb = vec![Vec3::ZERO; n];
    let mut alpha = vec![0.0f32; n];
    let mut weight = vec![0.0f32; n];
    let mut own_sum = vec![Vec3::ZERO; n];
    let mut own_sq = vec![Vec3::ZERO; n];
    let mut own_n = vec![0u32; n];
    let mut albedo = vec![Vec3::ZERO; n];
    let mut normal = vec![Vec3::ZERO; n];
    let mut depth = vec![0.0f32; n];
    let mut stats = RenderStats::default();
    for t in tiles {
        stats.samples += t.stats.samples;
        stats.rays += t.stats.rays;
        stats.nonfinite += t.stats.nonfinite;
        for ly in 0..t.h {
            let y = t.y0 + ly;
            if y < 0 || y >= height as i64 {
                continue;
            }
            for lx in 0..t.w {
                let x = t.x0 + lx;
                if x < 0 || x >= width as i64 {
                    continue;
                }
                let (i, j) = ((y * width as i64 + x) as usize, (ly * t.w + lx) as usize);
                rgb[i] += t.rgb[j];
                alpha[i] += t.alpha[j];
                weight[i] += t.weight[j];
                own_sum[i] += t.own_sum[j];
                own_sq[i] += t.own_sq[j];
                own_n[i] += t.own_n[j];
                albedo[i] += t.albedo[j];
                normal[i] += t.normal[j];
                depth[i] += t.depth[j];
            }
        }
    }
    for i in 0..n {
        let w = weight[i];
        if w > 0.0 {
            rgb[i] /= w;
            alpha[i] /= w;
        }
    }
    let mut film = Film { width, height, rgb, alpha, layers: Vec::new(), spp };
    let per_pixel =
        |v: &[Vec3], k: usize| -> Vec3 { if own_n[k] > 0 { v[k] / own_n[k] as f32 } else { Vec3::ZERO } };
    if job.aovs.albedo {
        film.layers.push(layer3("albedo", ["R", "G", "B"], (0..n).map(|k| per_pixel(&albedo, k))));
    }
    if job.aovs.normal {
        film.layers.push(layer3("normal", ["X", "Y", "Z"], (0..n).map(|k| per_pixel(&normal, k))));
    }
    if job.aovs.depth {
        let data =
            (0..n).map(|k| if own_n[k] > 0 { depth[k] / own_n[k] as f32 } else { f32::INFINITY }).collect();
        film.layers.push(Layer { name: "depth".into(), channels: vec!["Z".into()], data });
    }
    if job.aovs.variance {
        // Sample variance of the pixel's own samples divided by their count.
        film.layers.push(layer3(
            "variance",
            ["R", "G", "B"],
            (0..n).map(|k| {
                let c = own_n[k] as f32;
                if c < 2.0 {
                    return Vec3::ZERO;
                }
                let mean = own_sum[k] / c;
                ((own_sq[k] / c - mean * mean).max(Vec3::ZERO) * (c / (c - 1.0))) / c
            }),
        ));
    }
    if job.film.pixel_format == PixelFormat::Rgb {
        film.alpha.clear();
    }
    (film, stats)
}

fn layer3(name: &str, ch: [&str; 3], values: impl Iterator<Item = Vec3>) -> Layer {
    let mut data = Vec::new();
    for v in values {
        data.extend_from_slice(&[v.x, v.y, v.z]);
    }
    Layer { name: name.into(), channels: ch.iter().map(|c| c.to_string()).collect(), data }
}

impl TileAcc {
    fn new(job: &RenderJob, tx: u32, ty: u32, pad: i64) -> TileAcc {
        let (width, height) = (job.film.width, job.film.height);
        let px0 = tx * TILE;
        let py0 = ty * TILE;
        let px1 = (px0 + TILE).min(width);
        let py1 = (py0 + TILE).min(height);
        let x0 = px0 as i64 - pad;
        let y0 = py0 as i64 - pad;
        let w = (px1 - px0) as i64 + 2 * pad;
        let h = (py1 - py0) as i64 + 2 * pad;
        let m = (w * h) as usize;
        TileAcc {
            px0,
            py0,
            px1,
            py1,
            x0,
            y0,
            w,
            h,
            rgb: vec![Vec3::ZERO; m],
            alpha: vec![0.0; m],
            weight: vec![0.0; m],
            own_sum: vec![Vec3::ZERO; m],
            own_sq: vec![Vec3::ZERO; m],
            own_n: vec![0; m],
            albedo: vec![Vec3::ZERO; m],
            normal: vec![Vec3::ZERO; m],
            depth: vec![0.0; m],
            stats: RenderStats::default(),
            passes: 0,
        }
    }
}

/// Edge of the square pixel blocks whose camera rays are traced as one packet.
const BLOCK: u32 = 4;

/// Paths traced together at most: samples of a pass are split into
/// batches of whole samples over the tile, so memory stays bounded at any
/// spp. (256 measured no faster on the Cornell box: 0.997x, CPU time,
/// 12 interleaved rounds; it would also reorder non-box filter splats.)
const MAX_BATCH: u32 = 1024;

/// Buffers of [`render_tile`], reused from tile to tile on a thread (each
/// use starts by clearing them, so no tile sees another's data).
#[derive(Default)]
struct TileScratch {
    batch: Batch,
    results: Vec<SampleResult>,
    positions: Vec<Vec2>,
    block_index: Vec<u32>,
    /// The tile's pixels in block order.
    block_pixels: Vec<[u32; 2]>,
}

/// What a call of [`render_tile`] renders: samples `s0..s1` of every pixel
/// of its tile (the tile's pixels are in its [`TileAcc`]).
struct Tile<'a> {
    world: &'a World,
    job: &'a RenderJob<'a>,
    generator: &'a RayGenerator,
    s0: u32,
    s1: u32,
}

/// [`render_tile`], compiled for AVX2 when `avx2` (from
/// [`has_avx2`], detected once per render).
fn render_tile_dispatch(avx2: bool, tile: &Tile, acc: &mut TileAcc, scratch: &mut TileScratch) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` comes from `has_avx2`, which detected the feature.
        return unsafe { render_tile_avx2(tile, acc, scratch) };
    }
    let _ = avx2;
    render_tile(tile, acc, scratch);
}

/// [`render_tile`] with the inlined shading code compiled for AVX2: glam's
/// SSE operations get VEX three-operand forms. No FMA (Rust never fuses
/// `a * b + c`, so every result is the same bits as the portable copy).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
fn render_tile_avx2(tile: &Tile, acc: &mut TileAcc, scratch: &mut TileScratch) {
    render_tile(tile, acc, scratch);
}

/// Adds samples `s0..s1` of every pixel of the tile.
#[inline(always)]
fn render_tile(tile: &Tile, acc: &mut TileAcc, scratch: &mut TileScratch) {
    let &Tile { world, job, generator, s0, s1 } = tile;
    let pixels = (acc.px1 - acc.px0) * (acc.py1 - acc.py0);
    let per_batch = (MAX_BATCH / pixels.max(1)).max(1);
    let TileScratch { batch, results, positions, block_index, block_pixels } = scratch;
    let radiance_only = matches!(job.film.rfilter, Rfilter::Box) && job.aovs == Aovs::default();
    // Pixel (row-major in the tile) → its place in block order.
    let tw = acc.px1 - acc.px0;
    block_index.clear();
    block_index.resize(pixels as usize, 0);
    block_pixels.clear();
    let mut next = 0;
    for by in (acc.py0..acc.py1).step_by(BLOCK as usize) {
        for bx in (acc.px0..acc.px1).step_by(BLOCK as usize) {
            for py in by..(by + BLOCK).min(acc.py1) {
                for px in bx..(bx + BLOCK).min(acc.px1) {
                    block_index[((py - acc.py0) * tw + (px - acc.px0)) as usize] = next;
                    block_pixels.push([px, py]);
                    next += 1;
                }
            }
        }
    }
    for b0 in (s0..s1).step_by(per_batch as usize) {
        let b1 = (b0 + per_batch).min(s1);
        // Paths in packet order: per sample, 4×4 pixel blocks (path
        // `(s - b0) · pixels + block_index[pixel]`).
        // The records are written in place, field by field, and a path's
        // interaction is left as it is until its camera ray hits (nothing
        // reads it before): pushing whole records wrote its ~100 bytes of
        // placeholder and checked the capacity twice per path (this
        // code outside `trace_batch`: 2.33 -> 1.99 M instructions on the
        // 32² callgrind run).
        let n = ((b1 - b0) * pixels) as usize;
        batch.paths.truncate(n);
        batch.paths.resize(n, PATH0);
        batch.rays.truncate(n);
        batch.rays.resize(n, PATH0.ray);
        let (paths, rays) = (&mut batch.paths[..], &mut batch.rays[..]);
        positions.clear();
        // 8 pixels at a time: samplers and camera rays lane-wise.
        let origin = generator.origin();
        let mut j = 0;
        for s in b0..b1 {
            for chunk in block_pixels.chunks(8) {
                let (mut x, mut y) = ([0u32; 8], [0u32; 8]);
                for (i, &[px, py]) in chunk.iter().enumerate() {
                    (x[i], y[i]) = (px, py);
                }
                let mut smp = Sampler8::new(job.seed, &x, &y, s);
                let u = [smp.next_1d(), smp.next_1d()];
                let pos: [[f32; 8]; 2] = [
                    std::array::from_fn(|i| x[i] as f32 + u[0][i]),
                    std::array::from_fn(|i| y[i] as f32 + u[1][i]),
                ];
                let (d, tmin, tmax) = generator.generate8(&pos);
                for i in 0..chunk.len() {
                    let ray = Ray::new(origin, Vec3::new(d[0][i], d[1][i], d[2][i]), tmin[i], tmax[i]);
                    rays[j] = ray;
                    let path = &mut paths[j];
                    path.smp = smp.get(i);
                    path.ray = ray;
                    path.d = ray.d;
                    path.l = Vec3::ZERO;
                    path.throughput = Vec3::ONE;
                    path.eta = 1.0;
                    path.depth = 0;
                    path.prev_p = Vec3::ZERO;
                    path.prev_pdf = 0.0;
                    path.prev_delta = false;
                    j += 1;
                    // Film positions are only read by `accumulate` (-0.5%
                    // instructions without them: 93.65 -> 93.12 M).
                    if !radiance_only {
                        positions.push(Vec2::new(pos[0][i], pos[1][i]));
                    }
                }
            }
        }
        debug_assert_eq!(j, n);
        trace_batch(world, job.integrator, job.aovs.albedo, batch, results, &mut acc.stats.rays);
        // Accumulate in pixel order, samples in order within a pixel (the
        // order is fixed per tile, so the image does not depend on threads).
        if radiance_only {
            accumulate_box(acc, block_index, results, b1 - b0);
            continue;
        }
        for py in acc.py0..acc.py1 {
            for px in acc.px0..acc.px1 {
                let k = block_index[((py - acc.py0) * tw + (px - acc.px0)) as usize];
                for s in 0..b1 - b0 {
                    let j = (s * pixels + k) as usize;
                    accumulate(acc, job.film.rfilter, px, py, positions[j], results[j]);
                }
            }
        }
    }
}

/// [`accumulate`] of `spp` samples per pixel (`results` in batch order,
/// see [`render_tile`]) for a box filter and no AOVs: each sample adds
/// only to its own pixel's radiance, alpha and weight, so those three are
/// summed in registers, in the same order (same bits), and the own-pixel
/// statistics that only AOVs read are skipped. (-2.2% instructions on the
/// 32² callgrind run: 95.80 -> 93.65 M.)
fn accumulate_box(acc: &mut TileAcc, block_index: &[u32], results: &[SampleResult], spp: u32) {
    let pixels = (acc.px1 - acc.px0) * (acc.py1 - acc.py0);
    let tw = acc.px1 - acc.px0;
    let mut nonfinite = 0;
    for py in acc.py0..acc.py1 {
        for px in acc.px0..acc.px1 {
            let k = block_index[((py - acc.py0) * tw + (px - acc.px0)) as usize];
            let i = ((py as i64 - acc.y0) * acc.w + (px as i64 - acc.x0)) as usize;
            let (mut rgb, mut alpha, mut weight) = (acc.rgb[i], acc.alpha[i], acc.weight[i]);
            for s in 0..spp {
                let r = &results[(s * pixels + k) as usize];
                let mut l = r.l;
                if !l.is_finite() {
                    nonfinite += 1;
                    l = Vec3::ZERO;
                }
                rgb += l;
                alpha += r.alpha;
                weight += 1.0;
            }
            (acc.rgb[i], acc.alpha[i], acc.weight[i]) = (rgb, alpha, weight);
        }
    }
    acc.stats.samples += u64::from(pixels * spp);
    acc.stats.nonfinite += nonfinite;
}

/// Adds one sample at film position `pos` of pixel (`px`, `py`).
fn accumulate(acc: &mut TileAcc, filter: Rfilter, px: u32, py: u32, pos: Vec2, r: SampleResult) {
    let (x0, y0, w, h) = (acc.x0, acc.y0, acc.w, acc.h);
    let SampleResult { mut l, alpha, first } = r;
    acc.stats.samples += 1;
    if !l.is_finite() {
        acc.stats.nonfinite += 1;
        l = Vec3::ZERO;
    }
    // Own-pixel statistics.
    let k = ((py as i64 - y0) * w + (px as i64 - x0)) as usize;
    acc.own_sum[k] += l;
    acc.own_sq[k] += l * l;
    acc.own_n[k] += 1;
    acc.albedo[k] += first.albedo;
    acc.normal[k] += first.normal;
    acc.depth[k] += first.depth;
    // Splat with the reconstruction filter.
    if matches!(filter, Rfilter::Box) {
        acc.rgb[k] += l;
        acc.alpha[k] += alpha;
        acc.weight[k] += 1.0;
        return;
    }
    let radius = filter_radius(&filter);
    let (ix0, ix1) = ((pos.x - radius - 0.5).ceil() as i64, (pos.x + radius - 0.5).floor() as i64);
    let (iy0, iy1) = ((pos.y - radius - 0.5).ceil() as i64, (pos.y + radius - 0.5).floor() as i64);
    for iy in iy0.max(y0)..=iy1.min(y0 + h - 1) {
        let wy = filter_eval(&filter, iy as f32 + 0.5 - pos.y);
        if wy == 0.0 {
            continue;
        }
        for ix in ix0.max(x0)..=ix1.min(x0 + w - 1) {
            let wgt = wy * filter_eval(&filter, ix as f32 + 0.5 - pos.x);
            if wgt == 0.0 {
                continue;
            }
            let j = ((iy - y0) * w + (ix - x0)) as usize;
            acc.rgb[j] += l * wgt;
            acc.alpha[j] += alpha * wgt;
            acc.weight[j] += wgt;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::xml::load_scene;

    /// The Cornell box at `resx`×`resy` and `spp`, with its world.
    fn cornell(resx: u32, resy: u32, spp: u32) -> (crate::scene::Scene, World) {
        let defines =
            [("resx", resx), ("resy", resy), ("spp", spp)].map(|(k, v)| (k.to_string(), v.to_string()));
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.xml");
        let scene = load_scene(&path, &defines).unwrap();
        let world = World::build(&scene);
        (scene, world)
    }

    fn job_of(scene: &crate::scene::Scene, spp: u32) -> RenderJob<'_> {
        RenderJob {
            camera: &scene.camera,
            film: &scene.film,
            integrator: &scene.integrator,
            spp,
            seed: scene.sampler.seed,
            aovs: Aovs { albedo: true, normal: true, depth: true, variance: true },
        }
    }

    fn film_bits(f: &Film) -> Vec<u32> {
        let mut v: Vec<u32> = f.rgb.iter().flat_map(|c| c.to_array()).map(f32::to_bits).collect();
        v.extend(f.alpha.iter().map(|a| a.to_bits()));
        v.extend(f.layers.iter().flat_map(|l| l.data.iter().map(|x| x.to_bits())));
        v
    }

    fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
    }

    /// Passes run without barriers give the bits of one thread at 2 and 3
    /// threads, also with fewer tiles than threads (one tile: every job
    /// waits for the tile's previous pass on the other thread) and with
    /// partial tiles.
    #[test]
    fn barrier_free_passes_match_one_thread() {
        for (resx, resy) in [(16, 16), (24, 16), (40, 40)] {
            let (scene, world) = cornell(resx, resy, 20);
            let job = job_of(&scene, 20);
            let one = in_pool(1, || render(&world, &job, &RenderControl::none()));
            for threads in [2, 3] {
                let many = in_pool(threads, || render(&world, &job, &RenderControl::none()));
                assert_eq!(one.1, many.1, "{resx}x{resy}, {threads} threads: stats");
                assert_eq!(many.0.spp, 20);
                assert!(film_bits(&one.0) == film_bits(&many.0), "{resx}x{resy}, {threads} threads: image");
            }
        }
    }

    /// The box-filter, AOV-free accumulation gives the radiance, alpha and
    /// counters of the general one (all AOVs on), also for samples whose
    /// radiance is not finite (a NaN reflectance on the back wall).
    #[test]
    fn radiance_only_accumulation_matches_general_one() {
        let (scene, mut world) = cornell(24, 16, 6);
        for nan in [false, true] {
            if nan {
                for b in &mut world.bsdfs {
                    if let Bsdf::Diffuse { reflectance: Texture::Constant(rho) } = b {
                        *rho = Vec3::new(f32::NAN, rho.y, rho.z);
                        break;
                    }
                }
            }
            let job = job_of(&scene, 6);
            let plain = RenderJob { aovs: Aovs::default(), ..job };
            let general = render_on(&world, &job, &RenderControl::none(), has_avx2(), true);
            let fast = render_on(&world, &plain, &RenderControl::none(), has_avx2(), true);
            assert_eq!(general.1, fast.1, "nan {nan}: stats");
            assert_eq!(general.1.nonfinite > 0, nan, "nan {nan}: non-finite samples");
            assert!(fast.0.layers.is_empty());
            let bits = |f: &Film| {
                let mut v: Vec<u32> = f.rgb.iter().flat_map(|c| c.to_array()).map(f32::to_bits).collect();
                v.extend(f.alpha.iter().map(|a| a.to_bits()));
                v
            };
            assert!(bits(&general.0) == bits(&fast.0), "nan {nan}: image");
        }
    }

    /// Cancelling mid-pass (from the progress callback, after `k` jobs)
    /// stops after whole passes: the film holds the same spp in every
    /// pixel, and its bits are those of an uncancelled render of that spp
    /// (box filter: each sample only adds to its own pixel, in order).
    #[test]
    fn cancel_stops_after_whole_passes() {
        let (scene, world) = cornell(40, 24, 32);
        let pixels = 40 * 24;
        // 6 tiles, 16 passes of 2 spp.
        for (threads, k) in [(1, 1), (2, 1), (2, 7), (2, 20), (3, 5)] {
            let cancel = AtomicBool::new(false);
            let jobs = AtomicUsize::new(0);
            let progress = |_| {
                if jobs.fetch_add(1, Ordering::SeqCst) + 1 >= k {
                    cancel.store(true, Ordering::SeqCst);
                }
            };
            let control = RenderControl { progress: &progress, cancel: &cancel, checkpoint: None };
            let job = job_of(&scene, 32);
            let (film, stats) = in_pool(threads, || render(&world, &job, &control));
            assert!(film.spp > 0 && film.spp < 32 && film.spp % 2 == 0, "{threads}/{k}: spp {}", film.spp);
            assert!(film.spp as usize >= 2 * k.div_ceil(6), "{threads}/{k}: spp {}", film.spp);
            assert_eq!(stats.samples, pixels * film.spp as u64, "{threads}/{k}: whole passes");
            let whole = in_pool(1, || render(&world, &job_of(&scene, film.spp), &RenderControl::none()));
            assert_eq!(stats, whole.1, "{threads}/{k}: stats");
            assert!(film_bits(&film) == film_bits(&whole.0), "{threads}/{k}: image");
        }
        // Cancelled before the start: nothing rendered.
        let cancel = AtomicBool::new(true);
        let control = RenderControl { progress: &|_| {}, cancel: &cancel, checkpoint: None };
        let (film, stats) = in_pool(2, || render(&world, &job_of(&scene, 32), &control));
        assert_eq!((film.spp, stats.samples), (0, 0));
    }

    /// Checkpoints (due after every pass) see whole passes, in increasing
    /// spp, each the image of an uncancelled render of its spp, never the
    /// last pass; the final image is unchanged by them.
    #[test]
    fn checkpoints_see_whole_passes() {
        let (scene, world) = cornell(40, 24, 16);
        let job = job_of(&scene, 16);
        let plain = in_pool(1, || render(&world, &job, &RenderControl::none()));
        let seen = Mutex::new(Vec::new());
        let write = |f: &Film| seen.lock().unwrap().push((f.spp, film_bits(f)));
        let control = RenderControl {
            progress: &|_| {},
            cancel: &AtomicBool::new(false),
            checkpoint: Some((Duration::ZERO, &write)),
        };
        let (film, stats) = in_pool(2, || render(&world, &job, &control));
        assert_eq!(stats, plain.1);
        assert!(film_bits(&film) == film_bits(&plain.0), "checkpoints changed the image");
        let seen = seen.into_inner().unwrap();
        assert_eq!(seen.iter().map(|s| s.0).collect::<Vec<_>>(), (1..16).collect::<Vec<_>>());
        for (spp, bits) in &seen[..3] {
            let whole = in_pool(1, || render(&world, &job_of(&scene, *spp), &RenderControl::none()));
            assert!(*bits == film_bits(&whole.0), "checkpoint at {spp} spp");
        }
    }

    /// The AVX2 copy of the tile code and the portable one give the same
    /// bits (every BSDF of the materials scene, the Cornell box's lights),
    /// radiance and AOVs alike, with and without the 8-lane shading of
    /// constant diffuse vertices.
    #[test]
    fn avx2_copy_matches_portable_code() {
        if !has_avx2() {
            return;
        }
        let defines =
            [("resx", "24"), ("resy", "16"), ("spp", "4")].map(|(k, v)| (k.to_string(), v.to_string()));
        for name in ["materials.xml", "cornell-box.xml"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name);
            let scene = load_scene(&path, &defines).unwrap();
            let world = World::build(&scene);
            let job = RenderJob {
                camera: &scene.camera,
                film: &scene.film,
                integrator: &scene.integrator,
                spp: scene.sampler.sample_count,
                seed: scene.sampler.seed,
                aovs: Aovs { albedo: true, normal: true, depth: true, variance: true },
            };
            let portable = render_on(&world, &job, &RenderControl::none(), false, true);
            let avx2 = render_on(&world, &job, &RenderControl::none(), true, true);
            let one_vertex = render_on(&world, &job, &RenderControl::none(), true, false);
            let one_vertex_portable = render_on(&world, &job, &RenderControl::none(), false, false);
            assert_eq!(portable.1, avx2.1, "{name}: stats");
            assert_eq!(one_vertex.1, avx2.1, "{name}: stats");
            let bits = |f: &Film| {
                let mut v: Vec<u32> = f.rgb.iter().flat_map(|c| c.to_array()).map(f32::to_bits).collect();
                v.extend(f.alpha.iter().map(|a| a.to_bits()));
                v.extend(f.layers.iter().flat_map(|l| l.data.iter().map(|x| x.to_bits())));
                v
            };
            assert_eq!(portable.0.width, 24, "{name}: the defines reached the film");
            assert!(bits(&portable.0) == bits(&avx2.0), "{name}: the AVX2 tile code changed the image");
            assert!(bits(&one_vertex.0) == bits(&avx2.0), "{name}: the 8-lane shading changed the image");
            assert!(bits(&one_vertex_portable.0) == bits(&portable.0), "{name}: the portable 8-lane shading");
        }
    }
}
