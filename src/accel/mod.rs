//! Stage 4: primitives → BVH → closest [`Hit`] or occlusion.
//!
//! The BVH is built by obvhs over bounding boxes only. The default backend
//! ([`Backend::Bvh`], [`traverse`]) collapses obvhs's BVH2 into our own
//! 8-wide SIMD nodes and traverses them with our kernel; obvhs's shipped
//! CWBVH traversal ([`Backend::ObvhsCwbvh`]) is kept as a baseline, and
//! Embree ([`Backend::Embree`], cargo feature `embree`) as a yardstick. All
//! backends run our primitive tests ([`crate::intersect`]) except Embree,
//! which uses its own triangle test (its spheres and patches go to our
//! kernel beside it). The accel knows nothing of materials or shapes: a hit
//! names a primitive index in the order the primitives were given.
//!
//! Patches are custom primitives: [`Primitive::Patch`] indexes a
//! [`PatchStore`] of clipping pieces ([`ClipPatch`], world space) that the
//! accel owns, so a primitive stays 40 bytes whatever the patch degree. The
//! leaf test calls [`intersect_clip`] with the ray's current `tmax`.

use std::time::{Duration, Instant};

use obvhs::BvhBuildParams;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh;
use obvhs::ray::RayHit;

use std::sync::Arc;

use crate::intersect::bezier_clip::{ClipPatch, intersect_clip};
use crate::intersect::sphere::intersect_sphere;
use crate::intersect::triangle::{RayShear, intersect_triangle};
use crate::math::{Aabb, Ray, Vec2, Vec3, Vec3A};

#[cfg(feature = "embree")]
pub mod embree;
pub mod scenes;
pub mod subdiv;
pub mod traverse;

pub use subdiv::{SubdivMesh, SubdivPoint};

/// Which traversal answers the queries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Backend {
    /// obvhs's builder, our 8-wide traversal kernel ([`traverse`]).
    #[default]
    Bvh,
    /// obvhs's CWBVH with its shipped traversal (the baseline we measure against).
    ObvhsCwbvh,
    /// Embree 3 (`rtcIntersect1`/`rtcOccluded1`) for triangles; needs the
    /// cargo feature `embree`.
    Embree,
    /// As [`Backend::Embree`], and Catmull-Clark cages given to
    /// [`Accel::build_scene`] are subdivided by Embree natively
    /// ([`subdiv`]); needs the cargo feature `embree`.
    EmbreeSubdiv,
    /// As [`Backend::Embree`] in Embree's robust mode
    /// (`RTC_SCENE_FLAG_ROBUST`: its robust node test and watertight
    /// Plücker triangle test, the guarantees our kernel gives); needs the
    /// cargo feature `embree`.
    EmbreeRobust,
}

impl Backend {
    /// Whether this backend takes Catmull-Clark cages natively.
    pub fn native_subdiv(self) -> bool {
        self == Backend::EmbreeSubdiv
    }
}

/// Errors from building an accel.
#[derive(Debug, thiserror::Error)]
pub enum AccelError {
    #[error("the Embree backend needs loft built with `--features embree`")]
    EmbreeNotBuilt,
    #[error("Embree: {0}")]
    Embree(String),
    #[error("only --accel embree-subdiv takes subdivision cages natively")]
    SubdivNotNative,
    #[error("{0}")]
    Unsupported(String),
}

/// A primitive in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Primitive {
    Triangle([Vec3; 3]),
    Sphere {
        center: Vec3,
        radius: f32,
    },
    /// A piece of a Bézier patch: an index into the [`PatchStore`] given
    /// with the primitives ([`Accel::build_with_patches`]).
    Patch(u32),
}

/// The clipping pieces that [`Primitive::Patch`] indices refer to, in world
/// space (shared, not copied, between the accel's parts).
pub type PatchStore = Arc<[ClipPatch]>;

impl Primitive {
    /// The primitive's bounds; `patches` resolves [`Primitive::Patch`].
    pub fn bounds(&self, patches: &[ClipPatch]) -> Aabb {
        match *self {
            Primitive::Triangle(p) => Aabb::from_points(p),
            Primitive::Sphere { center, radius } => {
                Aabb { min: center - Vec3::splat(radius), max: center + Vec3::splat(radius) }
            }
            Primitive::Patch(i) => patches[i as usize].bounds,
        }
    }

    /// Distance and primitive-local (u, v) of the nearest hit in range:
    /// barycentrics b1, b2 for triangles, zero for spheres, the parent
    /// patch's (u, v) for patch pieces.
    #[inline]
    pub(crate) fn intersect(
        &self,
        ray: &Ray,
        shear: &RayShear,
        patches: &[ClipPatch],
    ) -> Option<(f32, Vec2)> {
        match self {
            Primitive::Triangle(p) => intersect_triangle(ray, shear, p),
            Primitive::Sphere { center, radius } => {
                intersect_sphere(ray, *center, *radius).map(|t| (t, Vec2::ZERO))
            }
            Primitive::Patch(i) => {
                let piece = &patches[*i as usize];
                // A leaf holds up to four pieces: skip those whose own box
                // the ray misses before the kernel projects their points.
                if !may_hit_box(ray, &piece.bounds) {
                    return None;
                }
                intersect_clip(ray, piece).map(|h| (h.t, h.uv))
            }
        }
    }
}

/// Conservative ray–box test in f64 on a box padded by 1e-6 of its extent:
/// false only if no point of `b` lies on the ray within `[tmin, tmax]`
/// (the kernel's hits lie inside the control-hull box it is given).
#[inline]
fn may_hit_box(ray: &Ray, b: &Aabb) -> bool {
    let (o, d) = (ray.o.as_dvec3(), ray.d.as_dvec3());
    let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
    let pad = 1e-6 * (hi - lo).max_element() + 1e-30;
    let (lo, hi) = (lo - pad, hi + pad);
    let (mut t0, mut t1) = (ray.tmin as f64, ray.tmax as f64);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < lo[k] || o[k] > hi[k] {
                return false;
            }
            continue;
        }
        let (a, c) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
        t0 = t0.max(a.min(c));
        t1 = t1.min(a.max(c));
    }
    t0 <= t1 * (1.0 + 1e-12)
}

/// Heap bytes of a patch store: the pieces and their control points.
pub fn patch_store_bytes(patches: &[ClipPatch]) -> usize {
    patches.iter().map(|p| std::mem::size_of::<ClipPatch>() + p.points.capacity() * 32).sum()
}

/// The closest hit: distance along the ray, the primitive's index (in the
/// order given to [`Accel::build`]) and its local parameters (barycentrics
/// b1, b2 for triangles, the parent patch's (u, v) for patch pieces).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: u32,
    pub uv: Vec2,
}

/// A BVH over primitives.
pub struct Accel {
    inner: Inner,
    /// Wall time of the build.
    pub build_time: Duration,
    num_primitives: usize,
}

enum Inner {
    Empty,
    Wide(traverse::WideBvh),
    Cwbvh(CwBvhAccel),
    #[cfg(feature = "embree")]
    Embree(embree::EmbreeAccel),
}

impl Accel {
    /// Builds the default backend ([`Backend::Bvh`]) over `prims` (on the
    /// current rayon pool). `prims` must not contain [`Primitive::Patch`]
    /// (use [`Accel::build_with_patches`]).
    pub fn build(prims: &[Primitive]) -> Accel {
        Self::build_with(prims, Backend::Bvh).expect("the default backend is always available")
    }

    /// Builds the given backend; fails only for [`Backend::Embree`] when the
    /// `embree` feature is off or the Embree device cannot be created.
    /// `prims` must not contain [`Primitive::Patch`].
    pub fn build_with(prims: &[Primitive], backend: Backend) -> Result<Accel, AccelError> {
        Self::build_scene(prims, Arc::from([]), &[], backend)
    }

    /// [`Accel::build_scene`] without native subdivision meshes.
    pub fn build_with_patches(
        prims: &[Primitive],
        patches: PatchStore,
        backend: Backend,
    ) -> Result<Accel, AccelError> {
        Self::build_scene(prims, patches, &[], backend)
    }

    /// Builds `backend` over `prims`, whose [`Primitive::Patch`] entries
    /// index `patches`, and, for [`Backend::EmbreeSubdiv`], the native
    /// subdivision meshes `subdivs` (other backends take none:
    /// [`AccelError::SubdivNotNative`]). Face `f` of `subdivs[m]` is hit as
    /// primitive `prims.len() + (faces of subdivs[..m]) + f`, with the
    /// backend's face parameters as `uv` (see [`Accel::eval_subdiv`]). With
    /// the Embree backends, triangles (and native subdivision faces) go to
    /// Embree and the rest (spheres, patches) to our kernel beside it.
    pub fn build_scene(
        prims: &[Primitive],
        patches: PatchStore,
        subdivs: &[SubdivMesh],
        backend: Backend,
    ) -> Result<Accel, AccelError> {
        debug_assert!(prims.iter().all(|p| match p {
            Primitive::Patch(i) => (*i as usize) < patches.len(),
            _ => true,
        }));
        let start = Instant::now();
        if !subdivs.is_empty() && !backend.native_subdiv() {
            return Err(AccelError::SubdivNotNative);
        }
        let num_primitives = prims.len() + subdivs.iter().map(|m| m.num_faces()).sum::<usize>();
        let inner = if num_primitives == 0 {
            Inner::Empty
        } else {
            match backend {
                Backend::Bvh => Inner::Wide(traverse::WideBvh::build_with_patches(prims, patches)),
                Backend::ObvhsCwbvh => Inner::Cwbvh(CwBvhAccel::build(prims, patches)),
                #[cfg(feature = "embree")]
                Backend::Embree | Backend::EmbreeSubdiv | Backend::EmbreeRobust => {
                    let robust = backend == Backend::EmbreeRobust;
                    Inner::Embree(embree::EmbreeAccel::build_scene(prims, patches, subdivs, robust)?)
                }
                #[cfg(not(feature = "embree"))]
                Backend::Embree | Backend::EmbreeSubdiv | Backend::EmbreeRobust => {
                    return Err(AccelError::EmbreeNotBuilt);
                }
            }
        };
        Ok(Accel { inner, build_time: start.elapsed(), num_primitives })
    }

    /// The limit surface at a hit on a native subdivision face (position,
    /// derivatives, UV); `None` for other primitives and backends.
    pub fn eval_subdiv(&self, hit: &Hit) -> Option<SubdivPoint> {
        match &self.inner {
            #[cfg(feature = "embree")]
            Inner::Embree(e) => e.eval_subdiv(hit),
            _ => {
                let _ = hit;
                None
            }
        }
    }

    pub fn num_primitives(&self) -> usize {
        self.num_primitives
    }

    /// Heap bytes of the structure and the primitive data it holds (nodes,
    /// leaf blocks, patch pieces with their control points). Embree's own
    /// memory is not visible here and counts as 0.
    pub fn memory_bytes(&self) -> usize {
        match &self.inner {
            Inner::Empty => 0,
            Inner::Wide(w) => w.memory_bytes(),
            Inner::Cwbvh(c) => c.memory_bytes(),
            #[cfg(feature = "embree")]
            Inner::Embree(e) => e.memory_bytes(),
        }
    }

    /// For the default backend: (8-wide nodes, inner nodes tested, leaves
    /// entered, 4-triangle blocks tested) of closest-hit queries over `rays`.
    #[doc(hidden)]
    pub fn closest_stats(&self, rays: &[Ray]) -> Option<[u64; 4]> {
        match &self.inner {
            Inner::Wide(w) => {
                let [a, b, c] = w.closest_stats(rays);
                Some([w.num_nodes() as u64, a, b, c])
            }
            _ => None,
        }
    }

    /// For the default backend: the tree's size and SAH cost
    /// ([`traverse::WideBvh::tree_stats`]).
    #[doc(hidden)]
    pub fn tree_stats(&self) -> Option<traverse::TreeStats> {
        match &self.inner {
            Inner::Wide(w) => Some(w.tree_stats()),
            _ => None,
        }
    }

    /// The closest hit with `t` in `[ray.tmin, ray.tmax)`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        match &self.inner {
            Inner::Empty => None,
            Inner::Wide(w) => w.intersect(ray),
            Inner::Cwbvh(c) => c.intersect(ray),
            #[cfg(feature = "embree")]
            Inner::Embree(e) => e.intersect(ray),
        }
    }

    /// Whether anything lies on the ray within `[ray.tmin, ray.tmax)`.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        match &self.inner {
            Inner::Empty => false,
            Inner::Wide(w) => w.occluded(ray),
            Inner::Cwbvh(c) => c.occluded(ray),
            #[cfg(feature = "embree")]
            Inner::Embree(e) => e.occluded(ray),
        }
    }
}

impl Accel {
    /// Closest hits of many rays (`out[i]` for `rays[i]`), traced as
    /// packets of 16 consecutive rays: order rays so that neighbours are
    /// alike (camera rays in 4×4 tiles, shadow rays from them). Our kernel
    /// traces packets only if `coherent`, and falls back to single rays for
    /// packets whose direction signs differ; scattered rays
    /// (`coherent = false`) go one by one, which beat 16-ray packets on
    /// bounce and shadow rays in every same-run measurement (kernel4, 3
    /// interleaved rounds, ratio to `rtcOccluded16`/`rtcIntersect16`:
    /// packets of the rays of one direction octant, shadow 0.58-0.75 ->
    /// 0.23-0.49 on B/C/T/K, bounce down to 0.08 on B; one packet bounded
    /// per sign on the mixed axes, B shadow 0.06 Mrays/s, K shadow +39%:
    /// interval bounds of diverging rays enter nearly every box). Embree uses
    /// `rtcIntersect16`, with its coherent-rays flag if `coherent`. Same
    /// results as [`Accel::intersect`] per ray. Since then scattered rays go
    /// to the per-ray closest-hit packets on AVX2
    /// (`WideBvh::intersect_scattered`), single rays without it. Same-run
    /// ratio to `rtcIntersect16` on the bench's bounce rays (EPYC, AVX2,
    /// 3 interleaved rounds), single -> per-ray packets: B 0.75 -> 0.87,
    /// C 0.67 -> 0.89, T 0.79 -> 0.90, K 1.74 -> 2.45. The renderer on the
    /// Cornell box (callgrind, 32x32, 16 spp): 91.35 -> 90.62 M instructions.
    pub fn intersect_stream(&self, rays: &[Ray], coherent: bool, out: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), out.len());
        if let Inner::Wide(w) = &self.inner {
            if !coherent {
                let n = traverse::PACKET;
                for (r, o) in rays.chunks(n).zip(out.chunks_mut(n)) {
                    w.intersect_scattered(r, o);
                }
                return;
            }
            let n = traverse::PACKET;
            for (r, o) in rays.chunks(n).zip(out.chunks_mut(n)) {
                w.intersect_packet(r, o);
            }
            return;
        }
        #[cfg(feature = "embree")]
        if let Inner::Embree(e) = &self.inner {
            for (r, o) in rays.chunks(16).zip(out.chunks_mut(16)) {
                e.intersect16(r, coherent, o);
            }
            return;
        }
        let _ = coherent;
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.intersect(r);
        }
    }

    /// Occlusion of many rays (`out[i]` for `rays[i]`); see
    /// [`Accel::intersect_stream`]. Scattered rays (`coherent = false`) go
    /// to the per-ray packet kernel on AVX2 and AVX-512
    /// (`WideBvh::occluded_scattered`: each child box against all 16 rays),
    /// one by one otherwise. Same-run ratio to `rtcOccluded16` on the
    /// bench's shadow rays, old (one by one) -> new, medians of 2 interleaved
    /// rounds on AVX-512: A 0.65 -> 0.79, B 0.56 -> 0.84, C 0.64 -> 0.88,
    /// T 0.78 -> 0.97, K 0.75 -> 1.35; on AVX2 (EPYC, 2 cores, 3 interleaved
    /// rounds, `LOFT_BENCH_CPU=3`): B 0.69 -> 0.93, C 0.73 -> 0.92,
    /// T 0.80 -> 0.98, K 0.92 -> 1.18.
    pub fn occluded_stream(&self, rays: &[Ray], coherent: bool, out: &mut [bool]) {
        assert_eq!(rays.len(), out.len());
        if let Inner::Wide(w) = &self.inner {
            if !coherent {
                let n = traverse::PACKET;
                for (r, o) in rays.chunks(n).zip(out.chunks_mut(n)) {
                    w.occluded_scattered(r, o);
                }
                return;
            }
            let n = traverse::PACKET;
            for (r, o) in rays.chunks(n).zip(out.chunks_mut(n)) {
                w.occluded_packet(r, o);
            }
            return;
        }
        #[cfg(feature = "embree")]
        if let Inner::Embree(e) = &self.inner {
            for (r, o) in rays.chunks(16).zip(out.chunks_mut(16)) {
                e.occluded16(r, coherent, o);
            }
            return;
        }
        let _ = coherent;
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.occluded(r);
        }
    }
}

/// obvhs's CWBVH with its shipped traversal and our primitive tests in the
/// closures; primitives in slot order.
struct CwBvhAccel {
    bvh: CwBvh,
    /// Primitives in BVH slot order.
    prims: Vec<Primitive>,
    /// Slot → index in the caller's order.
    ids: Vec<u32>,
    patches: PatchStore,
}

impl CwBvhAccel {
    fn build(prims: &[Primitive], patches: PatchStore) -> CwBvhAccel {
        let boxes: Vec<obvhs::aabb::Aabb> = prims
            .iter()
            .map(|p| {
                let b = p.bounds(&patches);
                obvhs::aabb::Aabb::new(Vec3A::from(b.min), Vec3A::from(b.max))
            })
            .collect();
        let bvh = build_cwbvh(&boxes, BvhBuildParams::medium_build(), &mut Duration::default());
        let ids: Vec<u32> = bvh.primitive_indices.clone();
        let ordered = ids.iter().map(|&i| prims[i as usize]).collect();
        CwBvhAccel { bvh, prims: ordered, ids, patches }
    }

    fn memory_bytes(&self) -> usize {
        self.bvh.nodes.capacity() * std::mem::size_of::<obvhs::cwbvh::node::CwBvhNode>()
            + self.bvh.primitive_indices.capacity() * 4
            + self.prims.capacity() * std::mem::size_of::<Primitive>()
            + self.ids.capacity() * 4
            + patch_store_bytes(&self.patches)
    }

    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let shear = RayShear::new(ray);
        let mut r = *ray;
        let mut uv = Vec2::ZERO;
        let mut hit = RayHit::none();
        let ob =
            obvhs::ray::Ray::new(Vec3A::from(ray.o), Vec3A::from(ray.d) + Vec3A::ZERO, ray.tmin, ray.tmax);
        let found = self.bvh.ray_traverse(ob, &mut hit, |_, slot| {
            match self.prims[slot].intersect(&r, &shear, &self.patches) {
                Some((t, puv)) => {
                    r.tmax = t;
                    uv = puv;
                    t
                }
                None => f32::INFINITY,
            }
        });
        found.then(|| Hit { t: hit.t, prim: self.ids[hit.primitive_id as usize], uv })
    }

    fn occluded(&self, ray: &Ray) -> bool {
        let shear = RayShear::new(ray);
        let ob =
            obvhs::ray::Ray::new(Vec3A::from(ray.o), Vec3A::from(ray.d) + Vec3A::ZERO, ray.tmin, ray.tmax);
        !self.bvh.ray_traverse_miss(ob, |_, slot| {
            match self.prims[slot].intersect(ray, &shear, &self.patches) {
                Some((t, _)) => t,
                None => f32::INFINITY,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampler::Sampler;

    #[test]
    fn matches_brute_force_on_random_triangles_and_spheres() {
        let mut s = Sampler::new(7, 0, 0, 0);
        let mut rnd = || Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
        let mut prims = Vec::new();
        for _ in 0..500 {
            let c = rnd() * 10.0;
            prims.push(Primitive::Triangle([c, c + rnd() - 0.5, c + rnd() - 0.5]));
        }
        for _ in 0..20 {
            prims.push(Primitive::Sphere { center: rnd() * 10.0, radius: 0.3 });
        }
        let accel = Accel::build(&prims);
        let mut hits = 0;
        for _ in 0..2000 {
            let o = rnd() * 12.0 - Vec3::ONE;
            let d = (rnd() - Vec3::splat(0.5)).normalize();
            let ray = Ray::new(o, d, 1e-4, f32::INFINITY);
            let shear = RayShear::new(&ray);
            let brute = prims
                .iter()
                .enumerate()
                .filter_map(|(i, p)| p.intersect(&ray, &shear, &[]).map(|(t, _)| (t, i as u32)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let got = accel.intersect(&ray);
            assert_eq!(got.map(|h| (h.t, h.prim)), brute);
            assert_eq!(accel.occluded(&ray), brute.is_some());
            hits += brute.is_some() as u32;
        }
        assert!(hits > 100, "test rays should hit something: {hits}");
    }

    #[test]
    fn axis_aligned_negative_zero_rays_hit() {
        // obvhs pitfall: -0.0 direction components miss everything.
        let prims = [Primitive::Triangle([
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(0.0, 0.0, 1.0),
        ])];
        let accel = Accel::build(&prims);
        let ray = Ray::new(Vec3::new(0.0, 1.0, 0.0), -Vec3::Y, 0.0, f32::INFINITY);
        assert!(accel.intersect(&ray).is_some());
        assert!(accel.occluded(&ray));
    }
}

#[cfg(test)]
mod traverse_tests {
    //! Our kernel and the obvhs baseline against brute force over the
    //! scalar primitive tests (the ground truth the kernel must reproduce
    //! bit for bit).
    use super::*;
    use crate::render::sampler::Sampler;

    fn brute(prims: &[Primitive], ray: &Ray) -> Option<Hit> {
        let shear = RayShear::new(ray);
        let mut best: Option<Hit> = None;
        for (i, p) in prims.iter().enumerate() {
            if let Some((t, uv)) = p.intersect(ray, &shear, &[])
                && best.is_none_or(|b| t < b.t)
            {
                best = Some(Hit { t, prim: i as u32, uv });
            }
        }
        best
    }

    fn backends(prims: &[Primitive]) -> Vec<(Backend, Accel)> {
        [Backend::Bvh, Backend::ObvhsCwbvh]
            .into_iter()
            .map(|b| (b, Accel::build_with(prims, b).unwrap()))
            .collect()
    }

    #[test]
    fn wide_bvh_matches_brute_force_on_100k_rays_through_a_random_soup() {
        let mut s = Sampler::new(11, 0, 0, 0);
        let mut rnd = || Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
        let mut prims = Vec::new();
        for _ in 0..1000 {
            let c = rnd() * 10.0;
            prims.push(Primitive::Triangle([c, c + rnd() - 0.5, c + rnd() - 0.5]));
        }
        for _ in 0..10 {
            prims.push(Primitive::Sphere { center: rnd() * 10.0, radius: 0.4 });
        }
        let accels = backends(&prims);
        let (mut hits, mut blocked) = (0, 0);
        for k in 0..100_000 {
            let o = rnd() * 12.0 - Vec3::ONE;
            let d = (rnd() - Vec3::splat(0.5)) * (1.0 + 3.0 * rnd().x);
            // A third of the rays are finite segments starting past 0.
            let (tmin, tmax) =
                if k % 3 == 0 { (0.5 * rnd().x, 1.0 + 4.0 * rnd().x) } else { (0.0, f32::INFINITY) };
            let ray = Ray::new(o, d, tmin, tmax);
            let want = brute(&prims, &ray);
            for (b, a) in &accels {
                assert_eq!(a.intersect(&ray), want, "{b:?}, ray {k}: {ray:?}");
                assert_eq!(a.occluded(&ray), want.is_some(), "{b:?}, ray {k}: {ray:?}");
            }
            hits += want.is_some() as u32;
            blocked += (want.is_some() && tmax.is_finite()) as u32;
        }
        assert!(hits > 10_000 && blocked > 1000, "rays should hit: {hits} {blocked}");
    }

    #[test]
    fn hit_range_is_half_open() {
        let tri = [Primitive::Triangle([
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(2.0, -1.0, 1.0),
            Vec3::new(-1.0, 2.0, 1.0),
        ])];
        for (b, a) in backends(&tri) {
            let at = |tmin, tmax| a.intersect(&Ray::new(Vec3::ZERO, Vec3::Z, tmin, tmax)).map(|h| h.t);
            assert_eq!(at(0.0, 1.0), None, "{b:?}: t == tmax is outside");
            assert_eq!(at(1.0, 2.0), Some(1.0), "{b:?}: t == tmin is inside");
            assert_eq!(at(0.0, f32::INFINITY), Some(1.0), "{b:?}");
            assert!(!a.occluded(&Ray::new(Vec3::ZERO, Vec3::Z, 0.0, 1.0)), "{b:?}");
        }
    }

    #[test]
    fn closed_mesh_matches_brute_force_and_never_leaks() {
        let prims = scenes::bumpy_torus(40, 20);
        let accels = backends(&prims);
        let (mut edge_ties, mut obvhs_off) = (0, 0);
        for ray in scenes::inside_rays(&prims, 100_000, 5) {
            let want = brute(&prims, &ray).expect("brute force leaked");
            for (b, a) in &accels {
                let got = a.intersect(&ray).unwrap_or_else(|| panic!("{b:?} leaked: {ray:?}"));
                assert!(a.occluded(&ray), "{b:?} leaked: {ray:?}");
                if *b == Backend::ObvhsCwbvh {
                    // Its node test is not conservative: near a shared vertex
                    // it may skip the box of the nearer of two hits 1 ulp apart.
                    obvhs_off += (got.t != want.t) as u32;
                    continue;
                }
                // Ties (shared edges and vertices) go to the smaller index,
                // as in brute force.
                assert_eq!(got, want, "{b:?}: {ray:?}");
                let shear = RayShear::new(&ray);
                edge_ties += prims.iter().enumerate().any(|(i, p)| {
                    i as u32 != want.prim && p.intersect(&ray, &shear, &[]).map(|h| h.0) == Some(want.t)
                }) as u32;
            }
        }
        eprintln!("shared-edge ties {edge_ties}, obvhs t off by rounding {obvhs_off}");
    }

    #[test]
    fn packets_match_single_rays() {
        let prims = scenes::bumpy_torus(200, 100);
        let a = Accel::build(&prims);
        let sets = scenes::ray_sets(&prims, &a, 256, 8);
        let mut packets = 0;
        // Camera tiles (mostly one packet each), bounces (signs differ:
        // single-ray fallback), shadow rays (origins differ).
        // Each traced as packets (coherent) and as scattered rays.
        for rays in [&sets.camera, &sets.bounce, &sets.shadow] {
            for coherent in [true, false] {
                let mut out = vec![None; rays.len()];
                a.intersect_stream(rays, coherent, &mut out);
                let mut occ = vec![false; rays.len()];
                a.occluded_stream(rays, coherent, &mut occ);
                for ((ray, h), o) in rays.iter().zip(&out).zip(&occ) {
                    assert_eq!(*h, a.intersect(ray), "{ray:?}");
                    assert_eq!(*o, a.occluded(ray), "{ray:?}");
                }
                packets += coherent as usize * out.len();
            }
        }
        assert!(packets > 100_000);
    }

    /// Packets of 16 rays from one point inside the tube aimed exactly at
    /// the vertices and edge midpoints of neighbouring triangles: most share
    /// their signs and permutation, so they take the 16-lane leaf test,
    /// whose lanes with an edge function exactly 0 must fall back to the
    /// scalar test; hits and occlusion must equal the single-ray kernel's.
    #[test]
    fn packets_aimed_at_shared_edges_match_single_rays_and_never_leak() {
        let prims = scenes::bumpy_torus(120, 60);
        let a = Accel::build(&prims);
        let mut s = Sampler::new(3, 0, 0, 0);
        let mut rays = Vec::new();
        for _ in 0..4000 {
            let k = (s.next_u32() as usize) % (prims.len() - 8);
            let phi = std::f32::consts::TAU * s.next_1d();
            let o = Vec3::new(phi.cos(), 0.0, phi.sin()) * 1.0;
            let mut targets = Vec::new();
            for p in &prims[k..k + 8] {
                let Primitive::Triangle(p) = *p else { unreachable!() };
                targets.extend([p[0], 0.5 * (p[0] + p[1])]);
            }
            for t in targets {
                rays.push(Ray::new(o, t - o, 0.0, f32::INFINITY));
            }
        }
        let mut out = vec![None; rays.len()];
        a.intersect_stream(&rays, true, &mut out);
        let mut segs = rays.clone();
        for r in &mut segs {
            r.tmax = 1e4;
        }
        let mut occ = vec![false; segs.len()];
        a.occluded_stream(&segs, true, &mut occ);
        for ((ray, h), o) in rays.iter().zip(&out).zip(&occ) {
            assert!(h.is_some(), "packet leak: {ray:?}");
            assert_eq!(*h, a.intersect(ray), "{ray:?}");
            assert!(*o, "packet occlusion leak: {ray:?}");
        }
    }

    #[test]
    fn large_closed_mesh_never_leaks() {
        let prims = scenes::bumpy_torus(400, 200);
        let a = Accel::build(&prims);
        for ray in scenes::inside_rays(&prims, 100_000, 9) {
            assert!(a.intersect(&ray).is_some(), "leak: {ray:?}");
            let mut seg = ray;
            seg.tmax = 1e4;
            assert!(a.occluded(&seg), "leak: {ray:?}");
        }
    }
}
