//! Packet traversal: up to [`PACKET`] rays whose direction signs agree
//! share one interval node test per node; leaf boxes are then tested per
//! ray, and triangles 16 rays per triangle on AVX-512 ([`WideBvh::leaf16`]),
//! 8 per triangle on AVX2 ([`WideBvh::leaf8`]), or one ray at a time with
//! the single-ray leaf tests. Split out of
//! `traverse.rs` so the packet and single-ray kernels can change apart; it
//! shares that module's nodes, leaves and ray set-up.

use super::*;

/// Packet leaves entered by at least this many rays test the rays 16 lanes
/// per triangle ([`WideBvh::leaf16`]), fewer rays go one by one (same-run
/// A/B: 3 beat 1 on the cube and the tea set, 1 beat 3 on the 100k torus by
/// less). Re-measured after the packet-setup work (5 interleaved rounds,
/// camera, ours16/embree16 medians, scenes B/C/T): 1, 2 and 3 within noise
/// (±3%), 5 worse on C by 7% and on T by 4%. Also measured and dropped: finishing
/// subtrees entered by at most 1, 2 or 4 rays as single rays (Embree's
/// hybrid mode), which needs the per-ray box test at every inner child and
/// lost 2-10% on B, C, T and K; and compiling the packet traversal with
/// AVX-512 (16-lane leaf filter), no gain (B and T -1%, C -7%, K -6%).
const LEAF16_MIN_RAYS: u32 = 3;

/// A closest-hit packet whose interval test enters at least this many
/// children of a node traces that node's subtree with per-ray box tests
/// (`WideBvh::closest_hybrid_in`, on AVX2): the packet is wide against the
/// boxes there, and each ray enters few of the boxes the interval enters.
/// Same-run `ours16` Mrays/s on camera rays (EPYC, AVX2, `LOFT_BENCH_CPU=3`,
/// medians of 4 interleaved rounds, A/B/C/T/K), never -> 6: 6.7 -> 8.0,
/// 15.7 -> 15.5, 35.9 -> 35.0, 37.4 -> 36.8, 44.5 -> 43.8; 5: A 8.2, B 15.3,
/// C 34.5, T 36.1, K 44.9. Counting only the inner children entered (3, 4,
/// 5), or switching only where every child is entered (3, 4, 6): A gained
/// less (at most 8.3 with B 13.6, 7.7 with B unchanged). The whole camera
/// stream as per-ray packets: A 7.3-7.7, B 12.2-12.7, T 30-31, K 36
/// (against 6.1-7.0, 14.9-15.9, 37-39, 29-47).
const LOOSE_MIN_CHILDREN: u32 = 6;

/// Rays traced together by [`WideBvh::intersect_packet`].
pub const PACKET: usize = 16;

/// A packet of up to [`PACKET`] rays whose direction components share their
/// signs per axis: the node test runs once per node on the packet's interval
/// bounds (origin box × reciprocal-direction box); leaf boxes are then
/// tested per ray, and triangles only for the rays that enter the leaf
/// (one by one, or 16 lanes per triangle: [`WideBvh::leaf16`]).
struct Packet<'a> {
    n: usize,
    /// The rays; their [`RayPre`] is made when a ray first reaches a leaf.
    rays: &'a [Ray],
    /// Per-ray SoA copies for the leaf filter and the leaf tests.
    o: [[f32; PACKET]; 3],
    d: [[f32; PACKET]; 3],
    rdir: [[f32; PACKET]; 3],
    tmin: [f32; PACKET],
    /// Interval bounds over the packet: per axis, the origin bound that
    /// gives the smallest distance to the near plane (`onear`) and the
    /// largest to the far plane (`ofar`), and the reciprocal directions'
    /// range `[rlo, rhi]` (one sign per axis).
    onear: [f32; 3],
    ofar: [f32; 3],
    rlo: [f32; 3],
    rhi: [f32; 3],
    tmin_lo: f32,
    near: [usize; 3],
    far: [usize; 3],
}

impl<'a> Packet<'a> {
    /// `None` when the direction signs differ within the packet. Lanes past
    /// the last ray repeat ray 0 (so the bounds need no masks), with
    /// `tmin = inf`. `avx2`: the CPU has AVX2 ([`WideBvh`]'s cached flag). The per-lane loops are branch-free, so they compile to
    /// SIMD ([`Packet::new_avx512`]: 16 lanes at once).
    #[cfg(test)]
    fn new(rays: &'a [Ray], avx2: bool) -> Option<Packet<'a>> {
        Self::build(rays, avx2, false)
    }

    /// [`Packet::new`]; with `any_signs` never `None`, for kernels that use
    /// only the per-ray rows (the interval bounds are then meaningless).
    #[inline(always)]
    fn build(rays: &'a [Ray], avx2: bool, any_signs: bool) -> Option<Packet<'a>> {
        debug_assert!(!rays.is_empty() && rays.len() <= PACKET);
        let n = rays.len();
        let mut o = [[0.0; PACKET]; 3];
        let mut d = [[0.0; PACKET]; 3];
        let mut tmin = [f32::INFINITY; PACKET];
        rays_to_soa(rays, avx2, &mut o, &mut d, &mut tmin);
        // As `RayPre::new`, so the per-ray filter computes the same bits. A
        // lane loop per row (no sign count in it, no loop over axes around
        // it), so it compiles to one 16-lane division per axis.
        let rdir = [rcp_row(&d[0]), rcp_row(&d[1]), rcp_row(&d[2])];
        let (mut near, mut far) = ([0; 3], [0; 3]);
        let (mut onear, mut ofar, mut rlo, mut rhi) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        if any_signs {
            // The per-ray kernels read only the rows: no bounds (their
            // min/max trees were ~4% of the closest-hit kernel's
            // instructions on the render's continuation rays).
            return Some(Packet {
                n,
                rays,
                o,
                d,
                rdir,
                tmin,
                onear,
                ofar,
                rlo,
                rhi,
                tmin_lo: 0.0,
                near,
                far,
            });
        }
        for a in 0..3 {
            (rlo[a], rhi[a]) = min_max16(&rdir[a]);
            // One sign per axis, or no packet (the rows chosen by `RayPre`);
            // the reciprocals are never zero, so the extremes tell.
            let neg = rhi[a] < 0.0;
            if neg != (rlo[a] < 0.0) && !any_signs {
                return None;
            }
            near[a] = 2 * a + neg as usize;
            far[a] = 2 * a + 1 - neg as usize;
            let (olo, ohi) = min_max16(&o[a]);
            // Near plane minus origin is smallest from the far side of the
            // origin box, which is the high side for positive directions.
            (onear[a], ofar[a]) = if neg { (olo, ohi) } else { (ohi, olo) };
        }
        let tmin_lo = min_max16(&tmin).0;
        Some(Packet { n, rays, o, d, rdir, tmin, onear, ofar, rlo, rhi, tmin_lo, near, far })
    }

    /// [`Packet::new`] compiled for AVX-512.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f")]
    fn new_avx512(rays: &'a [Ray], any_signs: bool) -> Option<Packet<'a>> {
        Self::build(rays, true, any_signs)
    }

    /// [`Packet::new`], with AVX-512 code if `avx512` (which implies `avx2`).
    #[inline(always)]
    fn make(rays: &'a [Ray], avx2: bool, avx512: bool) -> Option<Packet<'a>> {
        Self::make_with(rays, avx2, avx512, false)
    }

    /// [`Packet::make`], with `any_signs` as in [`Packet::build`].
    #[inline(always)]
    fn make_with(rays: &'a [Ray], avx2: bool, avx512: bool, any_signs: bool) -> Option<Packet<'a>> {
        #[cfg(target_arch = "x86_64")]
        if avx512 {
            // SAFETY: the caller checked the CPU.
            return unsafe { Self::new_avx512(rays, any_signs) };
        }
        let _ = avx512;
        Self::build(rays, avx2, any_signs)
    }

    /// The rays of the packet entering child box `lane` of `node` within
    /// their own `[tmin, tmax[j]]`.
    #[allow(clippy::needless_range_loop)] // lane loops
    #[inline(always)]
    fn filter(&self, node: &Node8, lane: usize, tmax: &[f32; PACKET]) -> u32 {
        let b: [f32; 6] = std::array::from_fn(|k| node.bounds[k][lane]);
        let mut mask = 0;
        for j in 0..PACKET {
            let mut t0 = self.tmin[j];
            let mut t1 = tmax[j];
            for a in 0..3 {
                let tn = (b[self.near[a]] - self.o[a][j]) * self.rdir[a][j];
                let tf = (b[self.far[a]] - self.o[a][j]) * self.rdir[a][j];
                t0 = if tn > t0 { tn } else { t0 };
                t1 = if tf < t1 { tf } else { t1 };
            }
            mask |= ((t0 <= t1 * ROBUST_FAR) as u32) << j;
        }
        mask & ((1u32 << self.n) - 1)
    }
}

/// The rays' origins, directions and `tmin` as SoA rows (lanes past the
/// last ray repeat ray 0, with `tmin = inf`). Kept out of line and compiled
/// without AVX2 on purpose: inlined into the AVX-512 `Packet::new` this loop
/// became seven 16-lane gathers, which a same-run profile showed stalling
/// (half of `Packet::new`'s samples on the first gather's result); plain
/// scalar moves are cheaper. With AVX2 (and [`Ray`] laid out as eight
/// floats), two 8×8 register transposes instead ([`rays_to_soa_avx2`]).
#[inline(never)]
fn rays_to_soa(
    rays: &[Ray],
    avx2: bool,
    o: &mut [[f32; PACKET]; 3],
    d: &mut [[f32; PACKET]; 3],
    tmin: &mut [f32; PACKET],
) {
    #[cfg(target_arch = "x86_64")]
    if RAY_IS_8_FLOATS && avx2 {
        // SAFETY: the CPU has AVX2 (the caller's flag); `Ray` is eight
        // floats (checked).
        unsafe { rays_to_soa_avx2(rays, o, d, tmin) };
        return;
    }
    rays_to_soa_scalar(rays, o, d, tmin);
}

/// [`rays_to_soa`] by scalar moves (`tmin` past the rays is left as it is).
#[inline(always)]
fn rays_to_soa_scalar(
    rays: &[Ray],
    o: &mut [[f32; PACKET]; 3],
    d: &mut [[f32; PACKET]; 3],
    tmin: &mut [f32; PACKET],
) {
    let n = rays.len();
    for j in 0..PACKET {
        let ray = &rays[if j < n { j } else { 0 }];
        for a in 0..3 {
            o[a][j] = ray.o[a];
            d[a][j] = ray.d[a];
        }
        if j < n {
            tmin[j] = ray.tmin;
        }
    }
}

/// `Ray` is `[o.x, o.y, o.z, d.x, d.y, d.z, tmin, tmax]` in memory (it is
/// not `repr(C)`, so this is checked rather than assumed).
const RAY_IS_8_FLOATS: bool = std::mem::size_of::<Ray>() == 32
    && std::mem::offset_of!(Ray, o) == 0
    && std::mem::offset_of!(Ray, d) == 12
    && std::mem::offset_of!(Ray, tmin) == 24
    && std::mem::offset_of!(Ray, tmax) == 28;

/// [`rays_to_soa`] as two 8×8 transposes: eight rays' 32-byte records as
/// eight rows, whose columns are then the SoA rows (the same bits). Same
/// profile as above (T, `ours16:camera`): `rays_to_soa` was 2.8% of the
/// samples, a quarter of them on the scalar moves' loads and stores.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
unsafe fn rays_to_soa_avx2(
    rays: &[Ray],
    o: &mut [[f32; PACKET]; 3],
    d: &mut [[f32; PACKET]; 3],
    tmin: &mut [f32; PACKET],
) {
    use std::arch::x86_64::*;
    debug_assert!(RAY_IS_8_FLOATS && !rays.is_empty() && rays.len() <= PACKET);
    let n = rays.len();
    // SAFETY: every ray is 8 floats (RAY_IS_8_FLOATS); rows are 16 floats.
    unsafe {
        for g in 0..PACKET / 8 {
            let row = |j: usize| {
                let j = 8 * g + j;
                _mm256_loadu_ps(&rays[if j < n { j } else { 0 }] as *const Ray as *const f32)
            };
            let (r0, r1, r2, r3, r4, r5, r6, r7) =
                (row(0), row(1), row(2), row(3), row(4), row(5), row(6), row(7));
            let (t0, t1) = (_mm256_unpacklo_ps(r0, r1), _mm256_unpackhi_ps(r0, r1));
            let (t2, t3) = (_mm256_unpacklo_ps(r2, r3), _mm256_unpackhi_ps(r2, r3));
            let (t4, t5) = (_mm256_unpacklo_ps(r4, r5), _mm256_unpackhi_ps(r4, r5));
            let (t6, t7) = (_mm256_unpacklo_ps(r6, r7), _mm256_unpackhi_ps(r6, r7));
            let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
            let s1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
            let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
            let s3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
            let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
            let s5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
            let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
            let s7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
            // Column k of the eight rows: field k (of the low s with the
            // high s for k < 4, their upper halves for k >= 4).
            let st = |dst: &mut [f32; PACKET], v| _mm256_storeu_ps(dst.as_mut_ptr().add(8 * g), v);
            st(&mut o[0], _mm256_permute2f128_ps::<0x20>(s0, s4));
            st(&mut o[1], _mm256_permute2f128_ps::<0x20>(s1, s5));
            st(&mut o[2], _mm256_permute2f128_ps::<0x20>(s2, s6));
            st(&mut d[0], _mm256_permute2f128_ps::<0x20>(s3, s7));
            st(&mut d[1], _mm256_permute2f128_ps::<0x31>(s0, s4));
            st(&mut d[2], _mm256_permute2f128_ps::<0x31>(s1, s5));
            st(tmin, _mm256_permute2f128_ps::<0x31>(s2, s6));
        }
    }
    tmin[n..].fill(f32::INFINITY);
}

/// [`finite_rcp`] of 16 lanes.
#[inline(always)]
fn rcp_row(d: &[f32; PACKET]) -> [f32; PACKET] {
    let mut r = [0.0; PACKET];
    for (r, &d) in r.iter_mut().zip(d) {
        *r = finite_rcp(d);
    }
    r
}

/// Minimum and maximum of 16 lanes as a halving tree of lane-wise selects
/// (which compiles to SIMD, unlike a fold of `f32::min`); the lanes hold no
/// NaN.
#[inline(always)]
fn min_max16(x: &[f32; PACKET]) -> (f32, f32) {
    let (mut lo, mut hi) = (*x, *x);
    let mut w = PACKET / 2;
    while w > 0 {
        for j in 0..w {
            lo[j] = if lo[j + w] < lo[j] { lo[j + w] } else { lo[j] };
            hi[j] = if hi[j + w] > hi[j] { hi[j + w] } else { hi[j] };
        }
        w /= 2;
    }
    (lo[0], hi[0])
}

/// The packet rays' [`RayPre`], each made when the ray first reaches a
/// leaf. (Measured and dropped: 32-byte aligned slots, a 96-byte stride
/// instead of 80 so no ray record straddles a cache line: camera +1-3%,
/// shadow -3% on B, C, T and K, 3 interleaved rounds.)
pub(super) struct LazyRayPre {
    pre: [MaybeUninit<RayPre>; PACKET],
    /// Bit `j`: `pre[j]` is written.
    have: u32,
}

impl LazyRayPre {
    pub(super) fn new() -> LazyRayPre {
        LazyRayPre { pre: [const { MaybeUninit::uninit() }; PACKET], have: 0 }
    }

    /// Ray `j`'s data (`rays[j]`, the same rays on every call).
    #[inline(always)]
    pub(super) fn get(&mut self, rays: &[Ray], j: usize) -> &RayPre {
        if self.have & (1 << j) == 0 {
            self.pre[j].write(RayPre::new(&rays[j]));
            self.have |= 1 << j;
        }
        // SAFETY: written just above or on an earlier call.
        unsafe { self.pre[j].assume_init_ref() }
    }

    /// [`LazyRayPre::get_avx2`] if `avx2` (the CPU has it), else
    /// [`LazyRayPre::get`].
    #[inline(always)]
    pub(super) fn get_on(&mut self, rays: &[Ray], j: usize, avx2: bool) -> &RayPre {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the caller's flag.
            return unsafe { self.get_avx2(rays, j) };
        }
        let _ = avx2;
        self.get(rays, j)
    }

    /// [`LazyRayPre::get`] made by [`RayPre::new_avx2`] (the same bits).
    ///
    /// # Safety
    /// The CPU has AVX2. (Not a `target_feature` function, so that it
    /// inlines into the AVX2 kernels: with the attribute LLVM kept it out of
    /// line, 66 instructions a call on the render's continuation rays.)
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(super) unsafe fn get_avx2(&mut self, rays: &[Ray], j: usize) -> &RayPre {
        if self.have & (1 << j) == 0 {
            // SAFETY: the caller's CPU has AVX2.
            self.pre[j].write(unsafe { RayPre::new_avx2(&rays[j]) });
            self.have |= 1 << j;
        }
        // SAFETY: written just above or on an earlier call.
        unsafe { self.pre[j].assume_init_ref() }
    }
}

/// The watertight axis `kz` of `permutation` for lane `j` of the SoA
/// direction rows: the largest |d| axis (ties as in `permutation`).
#[inline(always)]
pub(super) fn lane_kz(d: &[[f32; PACKET]; 3], j: usize) -> usize {
    let (x, y, z) = (d[0][j].abs(), d[1][j].abs(), d[2][j].abs());
    let x_max = ((x > y) & (x > z)) as usize;
    (1 - x_max) * (2 - (y > z) as usize)
}

/// The watertight-test axes and shears ([`RayShear`]) of every ray of a
/// packet whose rays share the axis permutation, in SoA.
struct PacketShear {
    k: [usize; 3],
    /// `[sx, sy, sz][ray]`.
    s: [[f32; PACKET]; 3],
}

impl Packet<'_> {
    /// `None` if the rays' permutations differ. The shears are computed
    /// as in [`RayShear::new`], one SIMD lane per ray.
    #[inline(always)]
    fn shear(&self) -> Option<PacketShear> {
        // `permutation` of every lane, on the SoA rows: the largest |d| axis
        // per lane (as in `permutation`), then the sign of d along it; lanes
        // past the last ray repeat ray 0.
        let mut kz = [0u32; PACKET];
        for (j, kz) in kz.iter_mut().enumerate() {
            *kz = lane_kz(&self.d, j) as u32;
        }
        if kz.iter().fold(0, |m, &k| m | (k ^ kz[0])) != 0 {
            return None;
        }
        let negs = self.d[kz[0] as usize].iter().fold(0, |m, &v| m + (v < 0.0) as u32);
        if negs != 0 && negs != PACKET as u32 {
            return None;
        }
        let k = permutation(self.rays[0].d);
        debug_assert!(self.rays.iter().all(|r| permutation(r.d) == k));
        let [kx, ky, kz] = k;
        let (dx, dy, dz) = (&self.d[kx], &self.d[ky], &self.d[kz]);
        let mut s = [[0.0; PACKET]; 3];
        for j in 0..PACKET {
            s[0][j] = dx[j] / dz[j];
            s[1][j] = dy[j] / dz[j];
            s[2][j] = 1.0 / dz[j];
        }
        Some(PacketShear { k, s })
    }
}

impl PacketShear {
    /// The shears of every lane of `p` for the axes `k` (lanes whose own
    /// permutation differs get values that the caller must mask out).
    #[inline(always)]
    fn for_axes(p: &Packet, k: [usize; 3]) -> PacketShear {
        let [kx, ky, kz] = k;
        let (dx, dy, dz) = (&p.d[kx], &p.d[ky], &p.d[kz]);
        let mut s = [[0.0; PACKET]; 3];
        for j in 0..PACKET {
            s[0][j] = dx[j] / dz[j];
            s[1][j] = dy[j] / dz[j];
            s[2][j] = 1.0 / dz[j];
        }
        PacketShear { k, s }
    }
}

mod hybrid;
mod hybrid_closest;
mod leaf8;
use leaf8::halves_with;

/// Without AVX-512, packet leaves test the rays of an 8-ray half with
/// [`WideBvh::leaf8`] if at least this many of them enter the leaf (the
/// rest one by one). Same-run ratios to `rtcIntersect16` on camera rays
/// (EPYC, AVX2, `LOFT_BENCH_CPU=3`, 3 interleaved rounds), one by one ->
/// `leaf8` from 3 rays: B 1.03 -> 1.11, C 0.99 -> 1.14, T 1.06 -> 1.13,
/// K 2.26 -> 3.38. In the per-ray occlusion packets (`hybrid`) 3, 5 and
/// never were within noise on shadow rays (3 rounds each, B 0.87-0.91,
/// C 0.88-0.92, T 0.93-0.97, K 1.05-1.10; SINGLE_MAX 2, 4, 6 and 8 likewise).
const LEAF8_MIN_RAYS: u32 = 3;

impl WideBvh {
    /// The triangle-only `leaf` against the packet rays in `rays`, 16 rays
    /// per triangle in AVX-512 lanes, with the operations of
    /// [`intersect_triangle`] in the same order (so the same bits), and in
    /// the same triangle order as [`tri4_closest`]: per block, the lanes
    /// without a zero edge function first, then those lanes through the
    /// scalar test. Closest hits update `best` and `tmax`; with `any`, an
    /// occluded ray gets `t = -inf`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)] // lane loops
    fn leaf16(
        &self,
        leaf: u32,
        p: &Packet,
        sh: &PacketShear,
        rays: u32,
        best: &mut [Best; PACKET],
        tmax: &mut [f32; PACKET],
        any: bool,
    ) {
        use std::arch::x86_64::*;
        let (ts, tc, _, _) = self.leaf_ranges(leaf);
        let [kx, ky, kz] = sh.k;
        // SAFETY: every row is 16 floats; AVX-512F is enabled.
        unsafe {
            let ld = |a: &[f32; PACKET]| _mm512_loadu_ps(a.as_ptr());
            let (ox, oy, oz) = (ld(&p.o[kx]), ld(&p.o[ky]), ld(&p.o[kz]));
            let (sx, sy, sz) = (ld(&sh.s[0]), ld(&sh.s[1]), ld(&sh.s[2]));
            let tmin = ld(&p.tmin);
            let zero = _mm512_setzero_ps();
            let mut active = rays;
            // Candidate limits: ties with the current hit pass (closest).
            let mut lim: [f32; PACKET] =
                std::array::from_fn(|j| if any { tmax[j] } else { best[j].tmax_incl() });
            for b in &self.tris[ts..ts + tc] {
                let mut zlanes = [0u32; 4];
                for l in 0..4 {
                    if b.ids[l] == u32::MAX || active == 0 {
                        continue;
                    }
                    let vert = |v: usize| {
                        let x = _mm512_sub_ps(_mm512_set1_ps(b.p[v][kx][l]), ox);
                        let y = _mm512_sub_ps(_mm512_set1_ps(b.p[v][ky][l]), oy);
                        let z = _mm512_sub_ps(_mm512_set1_ps(b.p[v][kz][l]), oz);
                        (
                            _mm512_sub_ps(x, _mm512_mul_ps(sx, z)),
                            _mm512_sub_ps(y, _mm512_mul_ps(sy, z)),
                            _mm512_mul_ps(sz, z),
                        )
                    };
                    let (ax, ay, az) = vert(0);
                    let (bx, by, bz) = vert(1);
                    let (cx, cy, cz) = vert(2);
                    let u = _mm512_sub_ps(_mm512_mul_ps(cx, by), _mm512_mul_ps(cy, bx));
                    let v = _mm512_sub_ps(_mm512_mul_ps(ax, cy), _mm512_mul_ps(ay, cx));
                    let w = _mm512_sub_ps(_mm512_mul_ps(bx, ay), _mm512_mul_ps(by, ax));
                    let eq = |x| _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(x, zero);
                    let ge = |x| _mm512_cmp_ps_mask::<_CMP_GE_OQ>(x, zero);
                    let le = |x| _mm512_cmp_ps_mask::<_CMP_LE_OQ>(x, zero);
                    let zm = (eq(u) | eq(v) | eq(w)) as u32;
                    let sign = ((ge(u) & ge(v) & ge(w)) | (le(u) & le(v) & le(w))) as u32;
                    zlanes[l] = zm & active;
                    let cand = sign & !zm & active;
                    if cand == 0 {
                        continue;
                    }
                    let det = _mm512_add_ps(_mm512_add_ps(u, v), w);
                    let tsc = _mm512_add_ps(
                        _mm512_add_ps(_mm512_mul_ps(u, az), _mm512_mul_ps(v, bz)),
                        _mm512_mul_ps(w, cz),
                    );
                    let inv = _mm512_div_ps(_mm512_set1_ps(1.0), det);
                    let t = _mm512_mul_ps(tsc, inv);
                    let ok = cand
                        & _mm512_cmp_ps_mask::<_CMP_NEQ_UQ>(det, zero) as u32
                        & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(t, tmin) as u32
                        & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(t, ld(&lim)) as u32;
                    if ok == 0 {
                        continue;
                    }
                    if any {
                        for j in Bits(ok) {
                            best[j].t = f32::NEG_INFINITY;
                            tmax[j] = f32::NEG_INFINITY;
                        }
                        active &= !ok;
                        continue;
                    }
                    let mut tt = [0.0f32; PACKET];
                    let mut b1 = [0.0f32; PACKET];
                    let mut b2 = [0.0f32; PACKET];
                    _mm512_storeu_ps(tt.as_mut_ptr(), t);
                    _mm512_storeu_ps(b1.as_mut_ptr(), _mm512_mul_ps(v, inv));
                    _mm512_storeu_ps(b2.as_mut_ptr(), _mm512_mul_ps(w, inv));
                    for j in Bits(ok) {
                        if best[j].beaten_by(tt[j], b.ids[l]) {
                            best[j] = Best { t: tt[j], prim: b.ids[l], uv: Vec2::new(b1[j], b2[j]) };
                            tmax[j] = tt[j];
                            lim[j] = best[j].tmax_incl();
                        }
                    }
                }
                // Lanes with an edge function exactly 0: the scalar test.
                for (l, &z) in zlanes.iter().enumerate() {
                    for j in Bits(z & active) {
                        let ray = Ray { tmax: lim[j], ..p.rays[j] };
                        let shear = RayShear::new(&p.rays[j]);
                        let Some((t, uv)) = intersect_triangle(&ray, &shear, &b.vertices(l)) else {
                            continue;
                        };
                        if any {
                            best[j].t = f32::NEG_INFINITY;
                            tmax[j] = f32::NEG_INFINITY;
                            active &= !(1 << j);
                        } else if best[j].beaten_by(t, b.ids[l]) {
                            best[j] = Best { t, prim: b.ids[l], uv };
                            tmax[j] = t;
                            lim[j] = best[j].tmax_incl();
                        }
                    }
                }
            }
        }
    }
}

/// Interval node test: a child is entered if any ray of the packet may hit
/// its box. Per axis the entry distance is bounded below by the least of the
/// products `(b - o) * r` over the origin and reciprocal-direction
/// intervals, and the exit distance above by the greatest. As `r` has one
/// sign per axis, the extreme `b - o` is known (`Packet::onear`, `ofar`) and
/// only the sign of that difference picks the end of `[rlo, rhi]`: one
/// product per plane instead of the least or greatest of four, and the same
/// value, since rounding is monotone. So the interval bounds every ray's own
/// computed slab distances, and the single-ray robustness margin carries
/// over.
#[allow(clippy::needless_range_loop)] // lane loops
#[inline(always)]
fn test_node_interval(n: &Node8, p: &Packet, tmax: f32, tnear: &mut [f32; 8]) -> u32 {
    let mut mask = 0;
    for i in 0..8 {
        let mut t0 = p.tmin_lo;
        let mut t1 = tmax;
        for a in 0..3 {
            let (r0, r1) = (p.rlo[a], p.rhi[a]);
            // Least of (bn - o) * r: with bn - onear ≥ 0 the smallest
            // reciprocal (r > 0: the smallest positive; r < 0: the most
            // negative, with bn - onear the largest difference), else the
            // largest. Greatest of (bf - o) * r: the other way round.
            let xn = n.bounds[p.near[a]][i] - p.onear[a];
            let xf = n.bounds[p.far[a]][i] - p.ofar[a];
            let tn = xn * if xn >= 0.0 { r0 } else { r1 };
            let tf = xf * if xf >= 0.0 { r1 } else { r0 };
            t0 = if tn > t0 { tn } else { t0 };
            t1 = if tf < t1 { tf } else { t1 };
        }
        tnear[i] = t0;
        mask |= ((t0 <= t1 * ROBUST_FAR) as u32) << i;
    }
    mask
}

impl WideBvh {
    /// Closest hits of up to [`PACKET`] rays traced as one packet
    /// (`out[j]` for `rays[j]`), identical to [`WideBvh::intersect`] per ray.
    /// Packets whose direction signs differ are traced ray by ray.
    pub fn intersect_packet(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        assert!(rays.len() <= PACKET && out.len() == rays.len());
        if self.nodes.is_empty() || rays.is_empty() {
            out.fill(None);
            return;
        }
        let Some(p) = Packet::make(rays, self.avx2, self.avx512) else {
            for (r, o) in rays.iter().zip(out.iter_mut()) {
                *o = self.intersect(r);
            }
            return;
        };
        let best = self.trace_packet(&p, rays, false);
        for (j, o) in out.iter_mut().enumerate() {
            let b = &best[j];
            *o = (b.prim != u32::MAX).then_some(Hit { t: b.t, prim: b.prim, uv: b.uv });
        }
    }

    /// Traces packet `p` (made from `rays`): per ray the closest hit, or
    /// with `any_hit` its occlusion (an occluded ray gets tmax = -inf, which
    /// retires it).
    fn trace_packet(&self, p: &Packet, rays: &[Ray], any_hit: bool) -> [Best; PACKET] {
        let mut best: [Best; PACKET] = std::array::from_fn(|j| Best {
            t: rays.get(j).map_or(f32::NEG_INFINITY, |r| r.tmax),
            prim: u32::MAX,
            uv: Vec2::ZERO,
        });
        self.with_stack(|stack| {
            #[cfg(target_arch = "x86_64")]
            if self.avx2 {
                // SAFETY: the CPU has AVX2 and POPCNT (checked at build).
                unsafe { self.packet_avx2(p, &mut best, stack, any_hit) };
                return;
            }
            self.packet_generic(p, &mut best, stack, any_hit);
        });
        best
    }

    /// Occlusion of up to [`PACKET`] rays traced as one packet.
    pub fn occluded_packet(&self, rays: &[Ray], out: &mut [bool]) {
        assert!(rays.len() <= PACKET && out.len() == rays.len());
        if self.nodes.is_empty() || rays.is_empty() {
            out.fill(false);
            return;
        }
        let Some(p) = Packet::make(rays, self.avx2, self.avx512) else {
            for (r, o) in rays.iter().zip(out.iter_mut()) {
                *o = self.occluded(r);
            }
            return;
        };
        let best = self.trace_packet(&p, rays, true);
        for (j, o) in out.iter_mut().enumerate() {
            *o = best[j].t == f32::NEG_INFINITY;
        }
    }

    #[cfg(target_arch = "x86_64")]
    /// With POPCNT too: `avx2` alone does not imply it, so every
    /// `count_ones` in the packet kernels was a ~12-instruction bit
    /// sequence (no `popcnt` in the whole binary). With it, the render
    /// (callgrind 32², 16 spp) 74.59 -> 74.38 M, the K camera packets
    /// 24.23 -> 23.66 M; `ours16` Mrays/s +1-5% (4 interleaved rounds;
    /// B shadow 7.13 -> 7.47, T shadow 8.41 -> 8.66, K camera 53.2 -> 54.2).
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn packet_avx2(
        &self,
        p: &Packet,
        best: &mut [Best; PACKET],
        stack: &mut [MaybeUninit<u64>],
        any: bool,
    ) {
        self.packet_generic(p, best, stack, any)
    }

    /// Packet traversal. Stack keys are `tnear bits << 32 | child`, where a
    /// leaf child is stored as `LEAF | parent node << 3 | lane` so its box
    /// can be re-read for the per-ray filter. With `any`, rays stop at their
    /// first hit (occlusion) and retire with `t = -inf`.
    #[inline(always)]
    fn packet_generic(
        &self,
        p: &Packet,
        best: &mut [Best; PACKET],
        stack: &mut [MaybeUninit<u64>],
        any: bool,
    ) {
        let mut tmax_arr: [f32; PACKET] = std::array::from_fn(|j| best[j].t);
        // Per-ray data for the leaf tests, made on first use.
        let mut pre = LazyRayPre::new();
        // The packet's shared watertight-test shear, made on first use.
        let mut shear: Option<Option<PacketShear>> = None;
        let packet_tmax =
            |t: &[f32; PACKET]| t.iter().fold(f32::NEG_INFINITY, |m, &x| if x > m { x } else { m });
        let mut tmax = packet_tmax(&tmax_arr);
        let mut sp = 0usize;
        let mut cur = 0u32;
        let mut tn = [0.0f32; 8];
        loop {
            if cur & LEAF == 0 {
                // SAFETY: inner child indices were written by `collapse`.
                let node = unsafe { self.nodes.get_unchecked(cur as usize) };
                let mut mask = test_node_interval(node, p, tmax, &mut tn);
                #[cfg(target_arch = "x86_64")]
                if !any
                    && self.avx2
                    && mask.count_ones() >= LOOSE_MIN_CHILDREN
                    && self.stack_need <= STACK_SIZE
                {
                    // The packet is wide against these boxes: its rays go on
                    // with their own box tests through this subtree.
                    if shear.is_none() {
                        shear = Some(p.shear());
                    }
                    let all = if p.n == PACKET { u32::MAX >> 16 } else { (1u32 << p.n) - 1 };
                    let sh = shear.as_ref().and_then(|s| s.as_ref());
                    // SAFETY: the CPU has AVX2 (checked at build); the stack
                    // bound was checked just above.
                    unsafe { self.closest_hybrid_in(cur, all, p, sh, &mut tmax_arr, best, &mut pre) };
                    tmax = packet_tmax(&tmax_arr);
                    mask = 0;
                }
                // All eight keys at once, each then stored whole (see
                // `closest_generic`).
                let keys: [u64; 8] = std::array::from_fn(|i| {
                    let c = node.child[i];
                    let c = if c & LEAF == 0 { c } else { LEAF | (cur << 3) | i as u32 };
                    ((tn[i].max(0.0).to_bits() as u64) << 32) | c as u64
                });
                if mask != 0 {
                    // Sorted far-to-near into place on the stack, as in
                    // `closest_generic`; the nearest is popped and entered.
                    let base = sp;
                    debug_assert!(sp + mask.count_ones() as usize <= stack.len());
                    // SAFETY: `stack_need` bounds the depth (7 per level, and
                    // the one entered); entries `base..sp` were written here.
                    unsafe {
                        while mask != 0 {
                            let i = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            insert_sorted(stack, base, &mut sp, keys[i]);
                        }
                        sp -= 1;
                        cur = stack.get_unchecked(sp).assume_init() as u32;
                    }
                    continue;
                }
            } else {
                let parent = &self.nodes[((cur & !LEAF) >> 3) as usize];
                let lane = (cur & 7) as usize;
                let mut rays = p.filter(parent, lane, &tmax_arr);
                if rays != 0 {
                    let leaf = parent.child[lane];
                    #[cfg(target_arch = "x86_64")]
                    if self.avx512 && leaf & MIXED == 0 && rays.count_ones() >= LEAF16_MIN_RAYS {
                        if shear.is_none() {
                            shear = Some(p.shear());
                        }
                        if let Some(Some(sh)) = &shear {
                            // SAFETY: the CPU has AVX-512F (checked at build).
                            unsafe { self.leaf16(leaf, p, sh, rays, best, &mut tmax_arr, any) };
                            rays = 0;
                        }
                    }
                    #[cfg(target_arch = "x86_64")]
                    if self.avx2 && !self.avx512 && leaf & MIXED == 0 && rays.count_ones() >= LEAF8_MIN_RAYS {
                        let g = halves_with(rays, LEAF8_MIN_RAYS);
                        if g != 0 {
                            if shear.is_none() {
                                shear = Some(p.shear());
                            }
                            if let Some(Some(sh)) = &shear {
                                // SAFETY: the CPU has AVX2 (checked at build).
                                unsafe { self.leaf8(leaf, p, sh, g, best, &mut tmax_arr, any) };
                                rays &= !g;
                            }
                        }
                    }
                    while rays != 0 {
                        let j = rays.trailing_zeros() as usize;
                        rays &= rays - 1;
                        let r = pre.get(p.rays, j);
                        if any {
                            if self.leaf_occluded(leaf, r) {
                                best[j].t = f32::NEG_INFINITY;
                            }
                        } else {
                            self.leaf_closest(leaf, r, &mut best[j]);
                        }
                        tmax_arr[j] = best[j].t;
                    }
                    tmax = packet_tmax(&tmax_arr);
                    if tmax == f32::NEG_INFINITY {
                        return;
                    }
                }
            }
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                // SAFETY: entries below `sp` were written above.
                let k = unsafe { stack.get_unchecked(sp).assume_init() };
                if f32::from_bits((k >> 32) as u32) <= tmax * ROBUST_FAR {
                    cur = k as u32;
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The interval node test picks one corner of the origin × reciprocal
    /// box per plane; it must give the same mask and entry distances as
    /// the least (greatest) of all four corner products, on random packets
    /// of every sign pattern, with origins inside, outside and on the boxes.
    #[test]
    #[allow(clippy::needless_range_loop)] // lane loops
    fn interval_node_test_matches_the_four_corner_bounds() {
        use crate::render::sampler::Sampler;
        let mut s = Sampler::new(3, 0, 0, 0);
        let mut u = |lo: f32, hi: f32| lo + (hi - lo) * s.next_1d();
        let mut checked = 0;
        for k in 0..2000 {
            let signs = k % 8;
            let base = Vec3::new(u(-2.0, 2.0), u(-2.0, 2.0), u(-2.0, 2.0));
            let spread = if k % 3 == 0 { 0.0 } else { u(0.0, 1.0) };
            let rays: Vec<Ray> = (0..PACKET)
                .map(|_| {
                    let o = base + spread * Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
                    let d: [f32; 3] = std::array::from_fn(|a| {
                        let m = u(1e-3, 1.0);
                        if signs >> a & 1 == 1 { -m } else { m }
                    });
                    Ray::new(o, Vec3::from(d), 0.0, f32::INFINITY)
                })
                .collect();
            let p = Packet::new(&rays, has_avx2()).expect("one sign per axis");
            let mut node = EMPTY_NODE;
            for i in 0..7 {
                for a in 0..3 {
                    let (c, h) = (u(-2.5, 2.5), u(0.0, 1.0));
                    // Some boxes have a face exactly at the base origin.
                    let lo = if i == 3 { base[a] } else { c - h };
                    node.bounds[2 * a][i] = lo;
                    node.bounds[2 * a + 1][i] = lo + 2.0 * h;
                }
            }
            let (olo, ohi): (Vec<f32>, Vec<f32>) = (0..3).map(|a| min_max16(&p.o[a])).unzip();
            let tmax = u(0.5, 8.0);
            let mut want_tn = [0.0f32; 8];
            let mut want = 0u32;
            for i in 0..8 {
                let (mut t0, mut t1) = (p.tmin_lo, tmax);
                for a in 0..3 {
                    let (bn, bf) = (node.bounds[p.near[a]][i], node.bounds[p.far[a]][i]);
                    let (r0, r1) = (p.rlo[a], p.rhi[a]);
                    let (n0, n1) = (bn - ohi[a], bn - olo[a]);
                    let (f0, f1) = (bf - ohi[a], bf - olo[a]);
                    let tn = (n0 * r0).min(n0 * r1).min(n1 * r0).min(n1 * r1);
                    let tf = (f0 * r0).max(f0 * r1).max(f1 * r0).max(f1 * r1);
                    t0 = t0.max(tn);
                    t1 = t1.min(tf);
                }
                want_tn[i] = t0;
                want |= ((t0 <= t1 * ROBUST_FAR) as u32) << i;
            }
            let mut got_tn = [0.0f32; 8];
            let got = test_node_interval(&node, &p, tmax, &mut got_tn);
            assert_eq!(got, want, "packet {k}");
            for i in 0..8 {
                if want >> i & 1 == 1 {
                    assert_eq!(got_tn[i], want_tn[i], "packet {k}, child {i}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 1000, "too few children entered: {checked}");
    }

    /// Camera packets spread from narrow to wide cones (so the interval
    /// test enters few children, or most, and the subtrees go on with
    /// per-ray box tests: `LOOSE_MIN_CHILDREN`), aimed at the torus, some
    /// at vertices, some segments ending before the surface: every ray gets
    /// the single-ray hit (t, prim, uv bits).
    #[test]
    fn wide_camera_packets_match_single_rays() {
        use crate::accel::scenes::bumpy_torus;
        use crate::render::sampler::Sampler;
        let prims = bumpy_torus(120, 60);
        let w = WideBvh::build(&prims);
        let mut s = Sampler::new(9, 0, 0, 0);
        let mut u = |lo: f32, hi: f32| lo + (hi - lo) * s.next_1d();
        let key = |h: &Option<Hit>| h.map(|h| (h.t.to_bits(), h.prim, h.uv.x.to_bits(), h.uv.y.to_bits()));
        let mut hits = 0;
        for k in 0..400 {
            let o = Vec3::new(u(-0.3, 0.3), 2.2 + u(0.0, 0.5), 2.6);
            let spread = [0.01, 0.1, 0.5, 2.0][k % 4];
            let aim = Vec3::new(u(-1.0, 1.0), 0.0, u(-1.0, 1.0)) - o;
            let rays: Vec<Ray> = (0..PACKET)
                .map(|j| {
                    let d = if j == 3 {
                        let Primitive::Triangle(p) = prims[(k * 37) % prims.len()] else { unreachable!() };
                        p[0] - o
                    } else {
                        aim + spread * Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0))
                    };
                    // One sign per axis (else the packet is traced ray by ray).
                    let d = Vec3::new(d.x.abs() * aim.x.signum(), -d.y.abs(), -d.z.abs());
                    let tmax = if j % 5 == 0 { u(0.5, 3.0) } else { f32::INFINITY };
                    Ray::new(o, d, 0.0, tmax)
                })
                .collect();
            let mut got = [None; PACKET];
            w.intersect_packet(&rays, &mut got);
            for (r, g) in rays.iter().zip(&got) {
                assert_eq!(key(g), key(&w.intersect(r)), "packet {k}: {r:?}");
                hits += g.is_some() as usize;
            }
        }
        assert!(hits > 2000, "rays should hit: {hits}");
    }

    /// The AVX2 transpose of a packet's rays gives the scalar copy's bits,
    /// for every packet size (lanes past the last ray: ray 0, `tmin = inf`).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn ray_transpose_matches_the_scalar_copy() {
        if !has_avx2() {
            return;
        }
        const { assert!(RAY_IS_8_FLOATS) };
        use crate::render::sampler::Sampler;
        let mut s = Sampler::new(5, 0, 0, 0);
        let mut u = || 4.0 * s.next_1d() - 2.0;
        let rays: Vec<Ray> = (0..PACKET)
            .map(|_| Ray { o: Vec3::new(u(), u(), u()), d: Vec3::new(u(), u(), u()), tmin: u(), tmax: u() })
            .collect();
        for n in 1..=PACKET {
            let mut want = ([[0.0; PACKET]; 3], [[0.0; PACKET]; 3], [f32::INFINITY; PACKET]);
            rays_to_soa_scalar(&rays[..n], &mut want.0, &mut want.1, &mut want.2);
            let mut got = ([[1.0; PACKET]; 3], [[1.0; PACKET]; 3], [1.0; PACKET]);
            // SAFETY: the CPU has AVX2 (checked above).
            unsafe { rays_to_soa_avx2(&rays[..n], &mut got.0, &mut got.1, &mut got.2) };
            let bits = |x: &[f32]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            for a in 0..3 {
                assert_eq!(bits(&got.0[a]), bits(&want.0[a]), "o[{a}], {n} rays");
                assert_eq!(bits(&got.1[a]), bits(&want.1[a]), "d[{a}], {n} rays");
            }
            assert_eq!(bits(&got.2), bits(&want.2), "tmin, {n} rays");
        }
    }
}
