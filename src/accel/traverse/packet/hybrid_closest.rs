//! Per-ray packet traversal for closest hits of scattered rays (AVX2): the
//! occlusion traversal of `hybrid` with each ray's own shrinking `tmax`,
//! children entered nearest first by the least entry distance of their
//! rays, stack entries carrying the rays' mask and each ray's own entry
//! distance (a ray whose hit is nearer than its own entry is dropped when
//! the entry is popped), and subtrees entered by few rays finished ray by
//! ray. Camera packets trace the subtrees where their interval test is
//! loose with it too (`closest_hybrid_in`, with `leaf8` at leaves).
//!
//! Per-ray entry distances on the stack instead of the child's least one
//! (same-run ratios to `rtcIntersect16` on bounce rays, EPYC AVX2,
//! `LOFT_BENCH_CPU=3`, medians of 3 interleaved rounds): A 0.76 -> 0.83,
//! B 0.88 -> 0.98, C 0.88 -> 1.04, T 0.89 -> 1.06, K 2.30 -> 2.48; the
//! render (callgrind, 32² 16 spp) 86.19 -> 83.06 M instructions with the
//! lean set-up of this commit. Measured and dropped: below a node whose
//! entered children are all leaves, each ray testing its leaves in its own
//! order (as a single ray): this kernel 25.95 -> 29.82 M on the render.

use super::*;

/// The children of `n` that the live rays enter within their own
/// `[tmin, tmax[j]]` (bit `i`; the rays in `hits[i]`), and per valid child
/// each ray's entry distance (`rows[i][j]`, `inf` for the rays that miss it
/// or are not live). The operations of `node_test_avx2` in `hybrid` (so each
/// ray's single-ray mask).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn node_test_closest_avx2(
    n: &Node8,
    p: &Packet,
    tmax: &[f32; PACKET],
    live: u32,
    hits: &mut [u32; 8],
    rows: &mut [[f32; PACKET]; 8],
) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY: rows are 16 floats, read as two halves of 8; `Node8` is
    // 64-byte aligned; AVX2 is enabled.
    unsafe {
        let bounds = n.bounds.as_ptr() as *const f32;
        // Children with a box; `& 0xff` as in `hybrid::node_test_avx2`.
        let valid = n.live & 0xff;
        *hits = [0; 8];
        let far = _mm256_set1_ps(ROBUST_FAR);
        let inf = _mm256_set1_ps(f32::INFINITY);
        let lane_bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        for h in 0..2 {
            let lm = (live >> (8 * h)) & 0xff;
            if lm == 0 {
                for i in Bits(valid) {
                    _mm256_storeu_ps(rows[i].as_mut_ptr().add(8 * h), inf);
                }
                continue;
            }
            let livev = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
                _mm256_and_si256(_mm256_set1_epi32(lm as i32), lane_bits),
                lane_bits,
            ));
            let ld = |a: &[f32; PACKET]| _mm256_loadu_ps(a.as_ptr().add(8 * h));
            let (o, r) =
                ([ld(&p.o[0]), ld(&p.o[1]), ld(&p.o[2])], [ld(&p.rdir[0]), ld(&p.rdir[1]), ld(&p.rdir[2])]);
            let (tmin, tm) = (ld(&p.tmin), ld(tmax));
            for i in Bits(valid) {
                let (t0, t1) = hybrid::slabs8(bounds, i, &o, &r, tmin, tm);
                let c = _mm256_and_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t0, _mm256_mul_ps(t1, far)), livev);
                _mm256_storeu_ps(rows[i].as_mut_ptr().add(8 * h), _mm256_blendv_ps(inf, t0, c));
                hits[i] |= (_mm256_movemask_ps(c) as u32) << (8 * h);
            }
        }
        let mut any = 0;
        for (i, &m) in hits.iter().enumerate() {
            any |= ((m != 0) as u32) << i;
        }
        any
    }
}

/// The least of the 16 lanes of `row` (no NaN).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn row_min_avx2(row: &[f32; PACKET]) -> f32 {
    use std::arch::x86_64::*;
    // SAFETY: 16 floats, read as two halves; AVX2 is enabled.
    unsafe {
        let x = _mm256_min_ps(_mm256_loadu_ps(row.as_ptr()), _mm256_loadu_ps(row.as_ptr().add(8)));
        let x = _mm256_min_ps(x, _mm256_permute2f128_ps::<1>(x, x));
        let x = _mm256_min_ps(x, _mm256_permute_ps::<0b0100_1110>(x));
        let x = _mm256_min_ps(x, _mm256_permute_ps::<0b1011_0001>(x));
        _mm256_cvtss_f32(x)
    }
}

/// The rays `j` with `row[j] <= tmax[j] * ROBUST_FAR` (their box entry is
/// not past their current hit).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn row_within_avx2(row: &[f32; PACKET], tmax: &[f32; PACKET]) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY: 16 floats, read as two halves; AVX2 is enabled.
    unsafe {
        let far = _mm256_set1_ps(ROBUST_FAR);
        let half = |h: usize| {
            let t = _mm256_loadu_ps(row.as_ptr().add(8 * h));
            let m = _mm256_mul_ps(_mm256_loadu_ps(tmax.as_ptr().add(8 * h)), far);
            _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t, m)) as u32
        };
        half(0) | half(1) << 8
    }
}

/// Packets entering an inner node with at most this many live rays trace
/// them one by one through its subtree. Ratios to `rtcIntersect16` on the
/// bench's bounce rays (EPYC, AVX2, `LOFT_BENCH_CPU=3`, medians of 3
/// interleaved rounds, from a build reading the settings from the
/// environment, which cost some of the gain: the final build gives
/// B 0.87, C 0.89, T 0.90, K 2.45; single rays B 0.74, C 0.67, T 0.82,
/// K 1.73): 2: B 0.76, C 0.75, T 0.77, K 1.78; 4: B 0.78, C 0.74,
/// T 0.79, K 1.81; 6: B 0.80, C 0.75, T 0.82, K 1.83; 8: B 0.81, C 0.76,
/// T 0.80, K 1.86, all with `leaf8` from 3 rays of a half; 4 with leaf
/// triangles tested one ray at a time: B 0.83, C 0.80, T 0.83, K 1.83.
/// Re-tuned on A and B (bounce, 3 interleaved rounds): 2: A 0.87, B 1.00;
/// 4: A 0.86, B 1.07; 6: A 0.88, B 1.02; 8: A 0.86, B 1.04 (within noise);
/// on A (2 more rounds) never 0.73, 16 (every ray alone from the root)
/// 0.81-0.84, 4 0.86-0.88: the per-ray packets gain ~5-10% over single
/// rays at the top of the tree; the rest of A's gap is the single-ray
/// kernel's.
const CLOSEST_SINGLE_MAX: u32 = 4;

impl WideBvh {
    /// Closest hits of up to [`PACKET`] rays of any directions (`out[j]` for
    /// `rays[j]`), the same as [`WideBvh::intersect`] per ray: the per-ray
    /// packet traversal on AVX2, the single-ray kernel otherwise.
    pub fn intersect_scattered(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        assert!(rays.len() <= PACKET && out.len() == rays.len());
        #[cfg(target_arch = "x86_64")]
        if self.avx2 && !self.nodes.is_empty() && !rays.is_empty() && self.stack_need <= STACK_SIZE {
            // SAFETY: the CPU has AVX2 and POPCNT (checked at build).
            unsafe { self.closest_hybrid_avx2(rays, out) };
            return;
        }
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.intersect(r);
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    #[allow(clippy::needless_range_loop)] // lane loops
    unsafe fn closest_hybrid_avx2(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        let p = Packet::make_with(rays, true, false, true).expect("any signs");
        let all = if p.n == PACKET { u32::MAX >> 16 } else { (1u32 << p.n) - 1 };
        let mut tmax: [f32; PACKET] =
            std::array::from_fn(|j| rays.get(j).map_or(f32::NEG_INFINITY, |r| r.tmax));
        let mut best: [Best; PACKET] =
            std::array::from_fn(|j| Best { t: tmax[j], prim: u32::MAX, uv: Vec2::ZERO });
        let mut pre = LazyRayPre::new();
        // SAFETY: the CPU has AVX2 (this function's feature).
        unsafe { self.closest_hybrid_in(0, all, &p, None, &mut tmax, &mut best, &mut pre) };
        for (j, o) in out.iter_mut().enumerate() {
            let b = &best[j];
            *o = (b.prim != u32::MAX).then_some(Hit { t: b.t, prim: b.prim, uv: b.uv });
        }
    }

    /// The per-ray closest-hit traversal of the subtree `root` for the rays
    /// in `rays_in` (which enter its box), updating their `best` and `tmax`
    /// (`tmax[j] == best[j].t`). Shared by the scattered rays and the camera
    /// packets' subtrees where the interval test is loose.
    ///
    /// # Safety
    /// The CPU has AVX2, and `self.stack_need <= STACK_SIZE`. (Not a
    /// `target_feature` function, so that it inlines into both AVX2 callers.)
    #[inline(always)]
    #[allow(clippy::needless_range_loop, clippy::too_many_arguments)] // lane loops
    pub(super) unsafe fn closest_hybrid_in(
        &self,
        root: u32,
        rays_in: u32,
        p: &Packet,
        shear: Option<&PacketShear>,
        tmax: &mut [f32; PACKET],
        best: &mut [Best; PACKET],
        pre: &mut LazyRayPre,
    ) {
        let single = |n: &Node8, r: &RayPre, tmax: f32, tn: &mut [f32; 8]| unsafe {
            test_node_avx2::<true>(n, r, tmax, tn)
        };
        let mut fixed = [MaybeUninit::<u64>::uninit(); STACK_SIZE];
        let stack = &mut fixed[..];
        let mut masks = [MaybeUninit::<u32>::uninit(); STACK_SIZE];
        // Per stack entry its rays' own entry distances: a popped entry
        // keeps the rays whose own entry is not past their hit.
        let mut entries = [MaybeUninit::<[f32; PACKET]>::uninit(); STACK_SIZE];
        let mut hits = [0u32; 8];
        let mut rows = [[0.0f32; PACKET]; 8];
        let mut sp = 0usize;
        let (mut cur, mut rays_in) = (root, rays_in);
        'outer: loop {
            if cur & LEAF == 0 && rays_in.count_ones() <= CLOSEST_SINGLE_MAX {
                for j in Bits(rays_in) {
                    let r = unsafe { pre.get_avx2(p.rays, j) };
                    self.closest_generic(
                        cur,
                        r,
                        &mut best[j],
                        &mut stack[sp..],
                        |_| (),
                        |n, _, t, tn| single(n, r, t, tn),
                    );
                    tmax[j] = best[j].t;
                }
            } else if cur & LEAF == 0 {
                // SAFETY: inner child indices were written by `collapse`.
                let node = unsafe { self.nodes.get_unchecked(cur as usize) };
                let mask = unsafe { node_test_closest_avx2(node, p, tmax, rays_in, &mut hits, &mut rows) };
                if mask != 0 {
                    self.prefetch_leaves(node, mask);
                    if mask & (mask - 1) == 0 {
                        // One child: entered, no ordering.
                        let i = mask.trailing_zeros() as usize;
                        (cur, rays_in) = (node.child[i], hits[i]);
                        continue 'outer;
                    }
                    // Far to near onto the stack (by the least entry
                    // distance of a child's rays), the nearest entered.
                    let mut keys = [0u64; 8];
                    let mut k = 0;
                    for i in Bits(mask) {
                        let tn = unsafe { row_min_avx2(&rows[i]) };
                        let key = (tn.max(0.0).to_bits() as u64) << 32 | i as u64;
                        let mut q = k;
                        while q > 0 && keys[q - 1] < key {
                            keys[q] = keys[q - 1];
                            q -= 1;
                        }
                        keys[q] = key;
                        k += 1;
                    }
                    for &key in &keys[..k - 1] {
                        let i = (key & 7) as usize;
                        debug_assert!(sp < stack.len());
                        // SAFETY: `stack_need` <= STACK_SIZE bounds the depth.
                        unsafe {
                            stack.get_unchecked_mut(sp).write(node.child[i] as u64);
                            masks.get_unchecked_mut(sp).write(hits[i]);
                            entries.get_unchecked_mut(sp).write(rows[i]);
                        }
                        sp += 1;
                    }
                    let i = (keys[k - 1] & 7) as usize;
                    (cur, rays_in) = (node.child[i], hits[i]);
                    continue 'outer;
                }
            } else {
                // (`leaf8` here measured worse than one by one on scattered
                // rays; see `CLOSEST_SINGLE_MAX`.) The leaf's ranges decoded once,
                // not per ray (callgrind: render 32x32 16 spp 76.34 ->
                // 75.55 M, this kernel 23.72 -> 22.93 M; accel bench K
                // `ours16` bounce 26.82 -> 26.25 M).
                // Camera packets (one permutation: `shear`) take `leaf8`.
                let mut left = rays_in;
                if let Some(sh) = shear
                    && cur & MIXED == 0
                    && left.count_ones() >= LEAF8_MIN_RAYS
                {
                    let g = halves_with(left, LEAF8_MIN_RAYS);
                    if g != 0 {
                        // SAFETY: the caller's CPU has AVX2.
                        unsafe { self.leaf8(cur, p, sh, g, best, tmax, false) };
                        left &= !g;
                    }
                }
                let (tris, others) = self.leaf_slices(cur);
                for j in Bits(left) {
                    let b = &mut best[j];
                    let mut lim = b.tmax_incl();
                    self.leaf_closest_in(tris, others, unsafe { pre.get_avx2(p.rays, j) }, b, &mut lim);
                    tmax[j] = b.t;
                }
            }
            loop {
                if sp == 0 {
                    break 'outer;
                }
                sp -= 1;
                // SAFETY: entries below `sp` were written above.
                let (c, m, e) = unsafe {
                    (
                        stack.get_unchecked(sp).assume_init() as u32,
                        masks.get_unchecked(sp).assume_init(),
                        entries.get_unchecked(sp).assume_init_ref(),
                    )
                };
                let live = m & unsafe { row_within_avx2(e, tmax) };
                if live != 0 {
                    (cur, rays_in) = (c, live);
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::scenes::bumpy_torus;
    use crate::render::sampler::Sampler;

    /// The per-ray closest-hit packets give every ray the single-ray hit
    /// (t, prim, uv bits): rays of mixed signs and permutations, aimed at
    /// vertices and edge midpoints, segments ending before and past the
    /// surface (so rays drop out of stack entries mid-packet), packets of
    /// every size 1..=16.
    #[test]
    fn hybrid_closest_hits_match_single_rays() {
        let prims = bumpy_torus(120, 60);
        let w = WideBvh::build(&prims);
        let mut s = Sampler::new(17, 0, 0, 0);
        let mut u = |lo: f32, hi: f32| lo + (hi - lo) * s.next_1d();
        let mut rays = Vec::new();
        for (k, win) in prims.windows(8).enumerate().step_by(29) {
            let o = match k % 3 {
                0 => Vec3::new(0.0, 2.2, 2.6),
                1 => Vec3::new(1.0, 0.0, 0.0),
                _ => Vec3::new(u(-2.0, 2.0), u(-2.0, 2.0), u(-2.0, 2.0)),
            };
            for p in win {
                let Primitive::Triangle(p) = *p else { unreachable!() };
                rays.push(Ray::new(o, p[1] - o, 0.0, u(0.5, 1.5)));
                rays.push(Ray::new(o, 0.5 * (p[1] + p[2]) - o, 0.0, f32::INFINITY));
                let d = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
                rays.push(Ray::new(o, d, u(0.0, 0.1), if k % 2 == 0 { u(0.1, 4.0) } else { f32::INFINITY }));
            }
        }
        let key = |h: &Option<Hit>| h.map(|h| (h.t.to_bits(), h.prim, h.uv.x.to_bits(), h.uv.y.to_bits()));
        let mut hits = 0;
        for n in 1..=PACKET {
            for c in rays.chunks(n) {
                let want: Vec<_> = c.iter().map(|r| key(&w.intersect(r))).collect();
                let mut got = [None; PACKET];
                w.intersect_scattered(c, &mut got[..c.len()]);
                let got: Vec<_> = got[..c.len()].iter().map(key).collect();
                assert_eq!(got, want, "{n} rays");
                hits += want.iter().filter(|h| h.is_some()).count();
            }
        }
        assert!(5 * hits > 2 * PACKET * rays.len(), "rays should hit: {hits} of {}", PACKET * rays.len());
    }
}
