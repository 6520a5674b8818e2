//! Embree 3 backend (cargo feature `embree`): the same triangles in an
//! Embree scene, answering [`Accel`](super::Accel) queries through
//! `rtcIntersect1` / `rtcOccluded1` (and `rtcIntersect16` / `rtcOccluded16`
//! for ray streams). Used as a yardstick for our kernel and as an
//! independent reference for hits.
//!
//! Only triangles go to Embree (its own, non-watertight Möller–Trumbore
//! test: hits at shared edges may differ from ours). Other primitive kinds
//! are traced by our wide BVH over just those primitives, and the nearer of
//! the two hits is kept.
//!
//! Embree treats the ray range as closed, `[tnear, tfar]`; we pass
//! `tfar = next_down(tmax)` to keep our half-open `[tmin, tmax)`.
//!
//! Reference: Embree 3 API (`rtcore_ray.h`, `rtcore_scene.h`), Wald et al.,
//! "Embree: a kernel framework for efficient CPU ray tracing", TOG 2014.

use std::ffi::CString;

use embree::sys;

use super::subdiv::{SubdivMesh, SubdivMode, SubdivPoint};
use super::traverse::WideBvh;
use super::{AccelError, Hit, PatchStore, Primitive};
use crate::math::{Ray, Vec2, Vec3};

/// An Embree device and committed scene over the triangles of a primitive
/// list (and, for [`Backend::EmbreeSubdiv`](super::Backend), Catmull-Clark
/// cages as native subdivision geometry), plus our BVH over the rest.
pub struct EmbreeAccel {
    device: sys::RTCDevice,
    scene: sys::RTCScene,
    /// Embree primID → caller-order primitive index.
    tri_ids: Vec<u32>,
    /// Per Embree geomID: `None` for the triangle geometry, else the
    /// subdivision geometry with the caller index of its face 0.
    geoms: Vec<Option<SubdivGeom>>,
    /// Non-triangle primitives, with their caller-order indices.
    others: Option<(WideBvh, Vec<u32>)>,
    /// Per-face hole flags of subdivision geometries with holes, read by
    /// [`skip_holes`] through the geometry's user pointer.
    #[allow(clippy::vec_box, reason = "Embree keeps a pointer to each: the box fixes its address")]
    holes: Vec<Box<HoleFlags>>,
}

/// Per-face hole flags; boxed so the user pointer stays valid.
struct HoleFlags {
    is_hole: Vec<bool>,
}

#[derive(Clone, Copy)]
struct SubdivGeom {
    /// Owned by the scene (the scene keeps its reference).
    handle: sys::RTCGeometry,
    first_prim: u32,
    num_faces: u32,
    has_uv: bool,
}

// SAFETY: a committed Embree scene is immutable and Embree documents
// rtcIntersect*/rtcOccluded*/rtcInterpolate as thread-safe on it; the
// handles are only released in `Drop`.
unsafe impl Send for EmbreeAccel {}
unsafe impl Sync for EmbreeAccel {}

impl Drop for EmbreeAccel {
    fn drop(&mut self) {
        // SAFETY: both handles were created by `build` and are released once.
        unsafe {
            sys::rtcReleaseScene(self.scene);
            sys::rtcReleaseDevice(self.device);
        }
    }
}

fn context(coherent: bool) -> sys::RTCIntersectContext {
    // rtcInitIntersectContext is an inline C function; same fields.
    sys::RTCIntersectContext {
        flags: if coherent {
            sys::RTCIntersectContextFlags::COHERENT
        } else {
            sys::RTCIntersectContextFlags::INCOHERENT
        },
        filter: None,
        instID: [u32::MAX],
    }
}

/// Our half-open `[tmin, tmax)` as Embree's closed `[tnear, tfar]`.
fn tfar(tmax: f32) -> f32 {
    if tmax == f32::INFINITY { tmax } else { tmax.next_down() }
}

fn rtc_ray(ray: &Ray) -> sys::RTCRay {
    sys::RTCRay {
        org_x: ray.o.x,
        org_y: ray.o.y,
        org_z: ray.o.z,
        tnear: ray.tmin,
        dir_x: ray.d.x,
        dir_y: ray.d.y,
        dir_z: ray.d.z,
        time: 0.0,
        tfar: tfar(ray.tmax),
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

fn mode(m: SubdivMode) -> sys::RTCSubdivisionMode {
    match m {
        SubdivMode::NoBoundary => sys::RTCSubdivisionMode::NO_BOUNDARY,
        SubdivMode::SmoothBoundary => sys::RTCSubdivisionMode::SMOOTH_BOUNDARY,
        SubdivMode::PinCorners => sys::RTCSubdivisionMode::PIN_CORNERS,
        SubdivMode::PinBoundary => sys::RTCSubdivisionMode::PIN_BOUNDARY,
        SubdivMode::PinAll => sys::RTCSubdivisionMode::PIN_ALL,
    }
}

/// A new geometry buffer of `count` items of `stride` bytes, as a slice of
/// `T` (`count * stride / size_of::<T>()` elements).
///
/// # Safety
/// `g` must be a valid geometry and `T` match `format`.
unsafe fn new_buffer<'a, T>(
    device: sys::RTCDevice,
    g: sys::RTCGeometry,
    kind: sys::RTCBufferType,
    slot: u32,
    format: sys::RTCFormat,
    stride: usize,
    count: usize,
) -> Result<&'a mut [T], AccelError> {
    // SAFETY: per the caller's contract; Embree allocates count * stride
    // bytes (plus padding) and returns null on failure.
    unsafe {
        let b = sys::rtcSetNewGeometryBuffer(g, kind, slot, format, stride, count) as *mut T;
        if b.is_null() {
            return Err(AccelError::Embree(format!(
                "buffer allocation failed: {:?}",
                sys::rtcGetDeviceError(device)
            )));
        }
        Ok(std::slice::from_raw_parts_mut(b, count * stride / std::mem::size_of::<T>()))
    }
}

impl EmbreeAccel {
    /// Builds an Embree scene (build quality MEDIUM, Embree's default) with
    /// as many build threads as the current rayon pool has.
    pub fn build(prims: &[Primitive]) -> Result<EmbreeAccel, AccelError> {
        Self::build_scene(prims, Default::default(), &[], false)
    }

    /// As [`EmbreeAccel::build`] for primitives whose [`Primitive::Patch`]
    /// entries index `patches`, plus `subdivs` as native Catmull-Clark
    /// geometry: face `f` of `subdivs[m]` is hit as primitive
    /// `prims.len() + (faces of subdivs[..m]) + f`. Triangles and subdivision
    /// faces go to Embree; spheres and patch pieces to our kernel beside it
    /// (Embree has no Bézier-clipping geometry; a user geometry would call
    /// the same kernel anyway). `robust`: the scene gets
    /// `RTC_SCENE_FLAG_ROBUST` (Embree's robust node test and watertight
    /// Plücker triangle test).
    pub fn build_scene(
        prims: &[Primitive],
        patches: PatchStore,
        subdivs: &[SubdivMesh],
        robust: bool,
    ) -> Result<EmbreeAccel, AccelError> {
        let config = CString::new(format!("threads={}", rayon::current_num_threads()))
            .map_err(|e| AccelError::Embree(e.to_string()))?;
        // SAFETY: plain Embree API calls on handles created here; buffer
        // writes stay within the item counts given to Embree.
        unsafe {
            let device = sys::rtcNewDevice(config.as_ptr());
            if device.is_null() {
                return Err(AccelError::Embree("rtcNewDevice failed".into()));
            }
            let scene = sys::rtcNewScene(device);
            let mut accel = EmbreeAccel {
                device,
                scene,
                tri_ids: Vec::new(),
                geoms: Vec::new(),
                others: None,
                holes: Vec::new(),
            };
            sys::rtcSetSceneBuildQuality(scene, sys::RTCBuildQuality::MEDIUM);
            if robust {
                sys::rtcSetSceneFlags(scene, sys::RTCSceneFlags::ROBUST);
            }

            let mut tris = Vec::new();
            let mut others = Vec::new();
            let mut other_ids = Vec::new();
            for (i, p) in prims.iter().enumerate() {
                match p {
                    Primitive::Triangle(v) => {
                        tris.push(*v);
                        accel.tri_ids.push(i as u32);
                    }
                    other => {
                        others.push(*other);
                        other_ids.push(i as u32);
                    }
                }
            }
            if !tris.is_empty() {
                let n = tris.len();
                let g = sys::rtcNewGeometry(device, sys::RTCGeometryType::TRIANGLE);
                let fill = || -> Result<(), AccelError> {
                    let vs: &mut [f32] = new_buffer(
                        device,
                        g,
                        sys::RTCBufferType::VERTEX,
                        0,
                        sys::RTCFormat::FLOAT3,
                        12,
                        3 * n,
                    )?;
                    let is: &mut [u32] =
                        new_buffer(device, g, sys::RTCBufferType::INDEX, 0, sys::RTCFormat::UINT3, 12, n)?;
                    for (k, t) in tris.iter().enumerate() {
                        for j in 0..3 {
                            vs[9 * k + 3 * j..9 * k + 3 * j + 3].copy_from_slice(&t[j].to_array());
                            is[3 * k + j] = (3 * k + j) as u32;
                        }
                    }
                    Ok(())
                };
                if let Err(e) = fill() {
                    sys::rtcReleaseGeometry(g);
                    return Err(e);
                }
                sys::rtcCommitGeometry(g);
                let id = sys::rtcAttachGeometry(scene, g) as usize;
                sys::rtcReleaseGeometry(g);
                accel.set_geom(id, None);
            }
            let mut first_prim = prims.len() as u32;
            for mesh in subdivs {
                let g = sys::rtcNewGeometry(device, sys::RTCGeometryType::SUBDIVISION);
                if let Err(e) = fill_subdiv(device, g, mesh) {
                    sys::rtcReleaseGeometry(g);
                    return Err(e);
                }
                if !mesh.holes.is_empty() {
                    let mut flags = Box::new(HoleFlags { is_hole: vec![false; mesh.num_faces()] });
                    for &h in &mesh.holes {
                        flags.is_hole[h as usize] = true;
                    }
                    sys::rtcSetGeometryUserData(g, flags.as_ref() as *const HoleFlags as *mut _);
                    sys::rtcSetGeometryIntersectFilterFunction(g, Some(skip_holes));
                    sys::rtcSetGeometryOccludedFilterFunction(g, Some(skip_holes));
                    accel.holes.push(flags);
                }
                sys::rtcCommitGeometry(g);
                let id = sys::rtcAttachGeometry(scene, g) as usize;
                sys::rtcReleaseGeometry(g);
                let num_faces = mesh.num_faces() as u32;
                accel.set_geom(
                    id,
                    Some(SubdivGeom { handle: g, first_prim, num_faces, has_uv: !mesh.face_uvs.is_empty() }),
                );
                first_prim += num_faces;
            }
            sys::rtcCommitScene(scene);
            let err = sys::rtcGetDeviceError(device);
            if err != sys::RTCError::NONE {
                return Err(AccelError::Embree(format!("scene build failed: {err:?}")));
            }
            if !others.is_empty() {
                accel.others = Some((WideBvh::build_with_patches(&others, patches), other_ids));
            }
            Ok(accel)
        }
    }

    /// Heap bytes on our side (id map, the kernel for non-triangles);
    /// Embree's own memory is not counted.
    pub fn memory_bytes(&self) -> usize {
        self.tri_ids.capacity() * 4
            + self.others.as_ref().map_or(0, |(w, ids)| w.memory_bytes() + ids.capacity() * 4)
    }

    fn set_geom(&mut self, id: usize, g: Option<SubdivGeom>) {
        if self.geoms.len() <= id {
            self.geoms.resize(id + 1, None);
        }
        self.geoms[id] = g;
    }

    /// A hit in our numbering.
    #[inline]
    fn hit(&self, geom: u32, prim: u32, t: f32, u: f32, v: f32) -> Hit {
        let prim = match self.geoms[geom as usize] {
            None => self.tri_ids[prim as usize],
            Some(s) => s.first_prim + prim,
        };
        Hit { t, prim, uv: Vec2::new(u, v) }
    }

    /// The limit surface at a hit on a subdivision face (`rtcInterpolate`);
    /// `None` if `hit.prim` is not a subdivision face.
    pub fn eval_subdiv(&self, hit: &Hit) -> Option<SubdivPoint> {
        let s = self
            .geoms
            .iter()
            .flatten()
            .find(|s| (s.first_prim..s.first_prim + s.num_faces).contains(&hit.prim))?;
        Some(interpolate(s.handle, hit.prim - s.first_prim, hit.uv, s.has_uv))
    }
}

/// Position, derivatives and UV of subdivision face `face` at Embree's
/// `(u, v)`.
fn interpolate(g: sys::RTCGeometry, face: u32, uv: Vec2, has_uv: bool) -> SubdivPoint {
    let (mut p, mut du, mut dv) = ([0f32; 3], [0f32; 3], [0f32; 3]);
    let mut args = sys::RTCInterpolateArguments {
        geometry: g,
        primID: face,
        u: uv.x,
        v: uv.y,
        bufferType: sys::RTCBufferType::VERTEX,
        bufferSlot: 0,
        P: p.as_mut_ptr(),
        dPdu: du.as_mut_ptr(),
        dPdv: dv.as_mut_ptr(),
        ddPdudu: std::ptr::null_mut(),
        ddPdvdv: std::ptr::null_mut(),
        ddPdudv: std::ptr::null_mut(),
        valueCount: 3,
    };
    // SAFETY: a committed subdivision geometry and output arrays of
    // valueCount floats.
    unsafe { sys::rtcInterpolate(&args) };
    let tex = has_uv.then(|| {
        let mut t = [0f32; 2];
        args.bufferType = sys::RTCBufferType::VERTEX_ATTRIBUTE;
        args.P = t.as_mut_ptr();
        args.dPdu = std::ptr::null_mut();
        args.dPdv = std::ptr::null_mut();
        args.valueCount = 2;
        // SAFETY: as above; attribute slot 0 holds FLOAT2 UVs.
        unsafe { sys::rtcInterpolate(&args) };
        Vec2::from_array(t)
    });
    SubdivPoint { p: Vec3::from_array(p), dpdu: Vec3::from_array(du), dpdv: Vec3::from_array(dv), uv: tex }
}

/// Filter callback rejecting hits on hole faces.
///
/// OpenSubdiv's holes only hide faces: the surface of their neighbours is
/// unchanged. Embree's hole buffer instead removes the faces from the
/// topology, which makes their edges boundaries and moves the neighbours
/// (measured in `tests/embree_subdiv.rs`). So hole faces stay in Embree's
/// mesh and their hits are dropped here.
unsafe extern "C" fn skip_holes(args: *const sys::RTCFilterFunctionNArguments) {
    // SAFETY: Embree passes valid arguments; the user pointer is the
    // `HoleFlags` kept alive in `EmbreeAccel::holes`; RTCHitN is laid out
    // as SoA arrays of N: Ng_x, Ng_y, Ng_z, u, v, primID, ...
    unsafe {
        let a = &*args;
        let holes = &(*(a.geometryUserPtr as *const HoleFlags)).is_hole;
        let n = a.N as usize;
        let prim = (a.hit as *const u32).add(5 * n);
        for i in 0..n {
            let valid = a.valid.add(i);
            if *valid != 0 && holes.get(*prim.add(i) as usize).copied().unwrap_or(false) {
                *valid = 0;
            }
        }
    }
}

/// Fills the buffers of a new subdivision geometry from `m`.
///
/// # Safety
/// `g` must be a new `RTC_GEOMETRY_TYPE_SUBDIVISION` geometry of `device`.
unsafe fn fill_subdiv(device: sys::RTCDevice, g: sys::RTCGeometry, m: &SubdivMesh) -> Result<(), AccelError> {
    use sys::{RTCBufferType as B, RTCFormat as F};
    // SAFETY: per the caller's contract; each buffer is written within the
    // count it was created with.
    unsafe {
        // Vertices and UVs with a 16-byte stride and zeroed padding: the
        // subdivision kernels load whole 4-wide vectors and check every lane
        // (`hasValidPositions`), so stride 12 (or 8) with the buffer's
        // uninitialised tail aborted at random.
        let nv = m.positions.len();
        let vs: &mut [f32] = new_buffer(device, g, B::VERTEX, 0, F::FLOAT3, 16, nv)?;
        for (k, p) in m.positions.iter().enumerate() {
            vs[4 * k..4 * k + 4].copy_from_slice(&[p.x, p.y, p.z, 0.0]);
        }
        let fs: &mut [u32] = new_buffer(device, g, B::FACE, 0, F::UINT, 4, m.face_sizes.len())?;
        fs.copy_from_slice(&m.face_sizes);
        let is: &mut [u32] = new_buffer(device, g, B::INDEX, 0, F::UINT, 4, m.face_verts.len())?;
        is.copy_from_slice(&m.face_verts);
        if !m.creases.is_empty() {
            let n = m.creases.len();
            let ci: &mut [u32] = new_buffer(device, g, B::EDGE_CREASE_INDEX, 0, F::UINT2, 8, n)?;
            let cw: &mut [f32] = new_buffer(device, g, B::EDGE_CREASE_WEIGHT, 0, F::FLOAT, 4, n)?;
            for (k, &(a, b, w)) in m.creases.iter().enumerate() {
                (ci[2 * k], ci[2 * k + 1], cw[k]) = (a, b, w);
            }
        }
        if !m.corners.is_empty() {
            let n = m.corners.len();
            let vi: &mut [u32] = new_buffer(device, g, B::VERTEX_CREASE_INDEX, 0, F::UINT, 4, n)?;
            let vw: &mut [f32] = new_buffer(device, g, B::VERTEX_CREASE_WEIGHT, 0, F::FLOAT, 4, n)?;
            for (k, &(v, w)) in m.corners.iter().enumerate() {
                (vi[k], vw[k]) = (v, w);
            }
        }
        sys::rtcSetGeometrySubdivisionMode(g, 0, mode(m.boundary));
        if !m.face_uvs.is_empty() {
            sys::rtcSetGeometryTopologyCount(g, 2);
            let ti: &mut [u32] = new_buffer(device, g, B::INDEX, 1, F::UINT, 4, m.face_uvs.len())?;
            ti.copy_from_slice(&m.face_uvs);
            sys::rtcSetGeometrySubdivisionMode(g, 1, mode(m.uv_boundary));
            sys::rtcSetGeometryVertexAttributeCount(g, 1);
            let ts: &mut [f32] = new_buffer(device, g, B::VERTEX_ATTRIBUTE, 0, F::FLOAT2, 16, m.uvs.len())?;
            for (k, t) in m.uvs.iter().enumerate() {
                ts[4 * k..4 * k + 4].copy_from_slice(&[t.x, t.y, 0.0, 0.0]);
            }
            sys::rtcSetGeometryVertexAttributeTopology(g, 0, 1);
        }
        sys::rtcSetGeometryTessellationRate(g, m.rate);
        Ok(())
    }
}

impl EmbreeAccel {
    /// The closest hit with `t` in `[ray.tmin, ray.tmax)` (`rtcIntersect1`).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let mut rh = sys::RTCRayHit { ray: rtc_ray(ray), hit: empty_hit() };
        let mut ctx = context(false);
        // SAFETY: valid scene, context and ray-hit structs.
        unsafe { sys::rtcIntersect1(self.scene, &mut ctx, &mut rh) };
        let tri = (rh.hit.geomID != u32::MAX)
            .then(|| self.hit(rh.hit.geomID, rh.hit.primID, rh.ray.tfar, rh.hit.u, rh.hit.v));
        self.merge_others(ray, tri)
    }

    fn merge_others(&self, ray: &Ray, tri: Option<Hit>) -> Option<Hit> {
        let Some((bvh, ids)) = &self.others else { return tri };
        let r = Ray { tmax: tri.map_or(ray.tmax, |h| h.t), ..*ray };
        match bvh.intersect(&r) {
            Some(h) => Some(Hit { prim: ids[h.prim as usize], ..h }),
            None => tri,
        }
    }

    /// Whether anything lies on the ray within `[ray.tmin, ray.tmax)`
    /// (`rtcOccluded1`).
    pub fn occluded(&self, ray: &Ray) -> bool {
        let mut r = rtc_ray(ray);
        let mut ctx = context(false);
        // SAFETY: valid scene, context and ray structs.
        unsafe { sys::rtcOccluded1(self.scene, &mut ctx, &mut r) };
        r.tfar == f32::NEG_INFINITY || self.others.as_ref().is_some_and(|(b, _)| b.occluded(ray))
    }

    /// Closest hits of up to 16 rays as one `rtcIntersect16` packet
    /// (`coherent` sets Embree's coherent-rays context flag).
    pub fn intersect16(&self, rays: &[Ray], coherent: bool, out: &mut [Option<Hit>]) {
        debug_assert!(rays.len() <= 16 && out.len() >= rays.len());
        let mut valid = Valid16([0; 16]);
        // SAFETY: RTCRayHit16 is plain old data.
        let mut rh: sys::RTCRayHit16 = unsafe { std::mem::zeroed() };
        for (i, ray) in rays.iter().enumerate() {
            valid.0[i] = -1;
            let r = &mut rh.ray;
            (r.org_x[i], r.org_y[i], r.org_z[i]) = (ray.o.x, ray.o.y, ray.o.z);
            (r.dir_x[i], r.dir_y[i], r.dir_z[i]) = (ray.d.x, ray.d.y, ray.d.z);
            (r.tnear[i], r.tfar[i], r.mask[i]) = (ray.tmin, tfar(ray.tmax), u32::MAX);
            rh.hit.geomID[i] = u32::MAX;
            rh.hit.instID[0][i] = u32::MAX;
        }
        let mut ctx = context(coherent);
        // SAFETY: 64-byte aligned valid mask and packet, valid scene.
        unsafe { sys::rtcIntersect16(valid.0.as_ptr(), self.scene, &mut ctx, &mut rh) };
        for (i, ray) in rays.iter().enumerate() {
            let tri = (rh.hit.geomID[i] != u32::MAX).then(|| {
                self.hit(rh.hit.geomID[i], rh.hit.primID[i], rh.ray.tfar[i], rh.hit.u[i], rh.hit.v[i])
            });
            out[i] = self.merge_others(ray, tri);
        }
    }

    /// Occlusion of up to 16 rays as one `rtcOccluded16` packet.
    pub fn occluded16(&self, rays: &[Ray], coherent: bool, out: &mut [bool]) {
        debug_assert!(rays.len() <= 16 && out.len() >= rays.len());
        let mut valid = Valid16([0; 16]);
        // SAFETY: RTCRay16 is plain old data.
        let mut r: sys::RTCRay16 = unsafe { std::mem::zeroed() };
        for (i, ray) in rays.iter().enumerate() {
            valid.0[i] = -1;
            (r.org_x[i], r.org_y[i], r.org_z[i]) = (ray.o.x, ray.o.y, ray.o.z);
            (r.dir_x[i], r.dir_y[i], r.dir_z[i]) = (ray.d.x, ray.d.y, ray.d.z);
            (r.tnear[i], r.tfar[i], r.mask[i]) = (ray.tmin, tfar(ray.tmax), u32::MAX);
        }
        let mut ctx = context(coherent);
        // SAFETY: 64-byte aligned valid mask and packet, valid scene.
        unsafe { sys::rtcOccluded16(valid.0.as_ptr(), self.scene, &mut ctx, &mut r) };
        for (i, ray) in rays.iter().enumerate() {
            out[i] =
                r.tfar[i] == f32::NEG_INFINITY || self.others.as_ref().is_some_and(|(b, _)| b.occluded(ray));
        }
    }
}

#[repr(C, align(64))]
struct Valid16([i32; 16]);

fn empty_hit() -> sys::RTCHit {
    sys::RTCHit {
        Ng_x: 0.0,
        Ng_y: 0.0,
        Ng_z: 0.0,
        u: 0.0,
        v: 0.0,
        primID: u32::MAX,
        geomID: u32::MAX,
        instID: [u32::MAX],
    }
}

#[cfg(test)]
mod tests {
    use super::super::scenes::{bumpy_torus, inside_rays, ray_sets};
    use super::super::{Accel, Backend, Primitive};
    use crate::intersect::triangle::{RayShear, intersect_triangle};
    use crate::math::{Ray, Vec3};
    use crate::render::sampler::Sampler;

    /// Our hit `t` for `prim` (None if our test misses it).
    fn our_t(prims: &[Primitive], prim: u32, ray: &Ray) -> Option<f32> {
        let Primitive::Triangle(p) = prims[prim as usize] else { return None };
        let wide = Ray { tmin: 0.0, tmax: f32::INFINITY, ..*ray };
        intersect_triangle(&wide, &RayShear::new(&wide), &p).map(|h| h.0)
    }

    #[test]
    fn embree_matches_our_hits_on_1m_rays() {
        let prims = bumpy_torus(316, 158);
        let ours = Accel::build(&prims);
        let emb = Accel::build_with(&prims, Backend::Embree).unwrap();
        // 1024² camera rays, their bounces and shadow rays, plus rays from
        // inside the tube.
        let sets = ray_sets(&prims, &ours, 1024, 3);
        let mut s = Sampler::new(4, 0, 0, 0);
        let inside: Vec<Ray> = (0..200_000)
            .map(|_| {
                let phi = std::f32::consts::TAU * s.next_1d();
                let o = Vec3::new(phi.cos(), 0.0, phi.sin());
                let d = Vec3::new(s.next_1d() - 0.5, s.next_1d() - 0.5, s.next_1d() - 0.5);
                Ray::new(o, d, 0.0, f32::INFINITY)
            })
            .collect();
        let (mut n, mut hits, mut edge_prim, mut edge_miss) = (0, 0, 0, 0);
        for rays in [&sets.camera, &sets.bounce, &inside] {
            for ray in rays.iter() {
                n += 1;
                match (ours.intersect(ray), emb.intersect(ray)) {
                    (None, None) => {}
                    (Some(a), Some(b)) => {
                        hits += 1;
                        if (a.t - b.t).abs() > 1e-5 * a.t {
                            // One test let the ray through an edge of the
                            // nearer hit (Embree's test is not watertight).
                            let near = if a.t < b.t { a } else { b };
                            assert!(min_bary(near.uv) < 1e-4, "ours {a:?} vs Embree {b:?}: {ray:?}");
                            edge_miss += 1;
                        } else if a.prim != b.prim {
                            // Only where both triangles meet the ray at the
                            // same distance: a shared edge or vertex.
                            let tb = our_t(&prims, b.prim, ray)
                                .or_else(|| Some(b.t).filter(|_| min_bary(b.uv) < 1e-4));
                            assert!(
                                tb.is_some_and(|t| (t - a.t).abs() <= 1e-5 * a.t),
                                "{a:?} vs {b:?}: {ray:?}"
                            );
                            edge_prim += 1;
                        }
                    }
                    (a, b) => {
                        // One test misses what the other hits: only at an edge.
                        let h = a.or(b).unwrap();
                        assert!(min_bary(h.uv) < 1e-4, "ours {a:?} vs Embree {b:?}: {ray:?}");
                        edge_miss += 1;
                    }
                }
            }
        }
        for ray in &sets.shadow {
            n += 1;
            if ours.occluded(ray) != emb.occluded(ray) {
                edge_miss += 1;
            }
        }
        eprintln!(
            "{n} rays, {hits} hits, {edge_prim} other prim at a shared edge, {edge_miss} edge hit/miss"
        );
        assert!(n >= 1_000_000 && hits > 400_000);
        assert!(edge_prim + edge_miss < n / 1000, "{edge_prim} + {edge_miss} edge disagreements");
    }

    /// Embree's robust mode (`--accel embree-robust`) on a closed mesh, from
    /// inside it, with a third of the rays aimed exactly at vertices and a
    /// third at edge midpoints, against our kernel (which never leaks
    /// there: `large_closed_mesh_never_leaks`). Off edges, the same hits:
    /// `t` within 1e-5 relative (the Plücker test rounds differently) and the
    /// same primitive, or another one meeting the ray at that `t` (a shared
    /// edge or vertex). Where they differ, the nearer hit lies on an edge or
    /// a vertex. Embree's robust mode differs on 17 times fewer rays than its
    /// default mode, but not on none: it passes through a few vertices that
    /// our kernel hits (no hit at all from inside the closed mesh).
    #[test]
    fn robust_embree_matches_our_hits_off_vertices() {
        let prims = bumpy_torus(400, 200);
        let ours = Accel::build(&prims);
        let robust = Accel::build_with(&prims, Backend::EmbreeRobust).unwrap();
        let fast = Accel::build_with(&prims, Backend::Embree).unwrap();
        let rays = inside_rays(&prims, 100_000, 9);
        // On an edge or a vertex, up to Embree's barycentrics (up to 5e-3
        // off next to a vertex: its `t` there is up to 3e-5 from ours).
        const EDGE: f32 = 1e-2;
        // Rays whose hit differs from ours (at another distance, or none).
        let mut through = [0u32; 2];
        let (mut other_prim, mut grazing) = (0, 0);
        for ray in &rays {
            let a = ours.intersect(ray).expect("our kernel leaked");
            // Grazing hits (the ray within about 1° of our triangle's plane)
            // are skipped: their distance and barycentrics are
            // ill-conditioned, and both Embree modes are off there by up to
            // 1e-4 in `t` and 1e-2 in the barycentrics.
            let Primitive::Triangle(p) = prims[a.prim as usize] else { unreachable!() };
            let cos = ray.d.normalize().dot((p[1] - p[0]).cross(p[2] - p[0]).normalize()).abs();
            if cos < 0.02 {
                grazing += 1;
                continue;
            }
            let tol = 1e-5 * a.t;
            for (k, e) in [&robust, &fast].into_iter().enumerate() {
                match e.intersect(ray) {
                    Some(b) if (a.t - b.t).abs() <= tol => {
                        if a.prim != b.prim {
                            let tb = our_t(&prims, b.prim, ray)
                                .or_else(|| Some(b.t).filter(|_| min_bary(b.uv) < EDGE));
                            assert!(tb.is_some_and(|t| (t - a.t).abs() <= tol), "{a:?} vs {b:?}: {ray:?}");
                            other_prim += (k == 0) as u32;
                        }
                    }
                    b => {
                        // The nearer hit lies on an edge or a vertex: one
                        // test passed through it (or, at an edge where the
                        // surface folds away from the ray, the other touched
                        // it).
                        let near = b.filter(|b| b.t < a.t).unwrap_or(a);
                        assert!(min_bary(near.uv) < EDGE, "ours {a:?} vs Embree ({k}) {b:?}: {ray:?}");
                        through[k] += 1;
                    }
                }
            }
        }
        eprintln!(
            "{} rays ({grazing} grazing, skipped): {other_prim} other primitive at a shared edge; \
             through an edge or vertex: robust {}, default {}",
            rays.len(),
            through[0],
            through[1]
        );
        // (100k rays: robust 269, default 4729.)
        assert!(4 * through[0] < through[1], "the robust mode should differ less: {through:?}");
        assert!((through[0] as usize) < rays.len() / 100, "{through:?}");
    }

    fn min_bary(uv: crate::math::Vec2) -> f32 {
        uv.x.min(uv.y).min(1.0 - uv.x - uv.y)
    }

    #[test]
    fn embree_streams_match_single_rays_and_spheres_merge() {
        let mut prims = bumpy_torus(64, 32);
        prims.push(Primitive::Sphere { center: Vec3::new(0.0, 0.5, 0.0), radius: 0.3 });
        let emb = Accel::build_with(&prims, Backend::Embree).unwrap();
        let ours = Accel::build(&prims);
        let sets = ray_sets(&prims, &ours, 128, 2);
        let mut out = vec![None; sets.camera.len()];
        emb.intersect_stream(&sets.camera, true, &mut out);
        let mut sphere_hits = 0;
        for (ray, h) in sets.camera.iter().zip(&out) {
            assert_eq!(*h, emb.intersect(ray));
            let o = ours.intersect(ray);
            assert_eq!(h.map(|h| h.prim == 64 * 32 * 2), o.map(|h| h.prim == 64 * 32 * 2));
            sphere_hits += o.is_some_and(|h| h.prim == 64 * 32 * 2) as u32;
        }
        assert!(sphere_hits > 100, "{sphere_hits}");
        let mut occ = vec![false; sets.shadow.len()];
        emb.occluded_stream(&sets.shadow, false, &mut occ);
        for (ray, o) in sets.shadow.iter().zip(&occ) {
            assert_eq!(*o, emb.occluded(ray));
        }
    }
}
