//! Per-ray packet traversal for occlusion (the shape of Embree's hybrid
//! `BVHNIntersectorKHybrid`): at every node each child box is tested against
//! every live ray of the packet, with the ray's own origin, reciprocal
//! direction, `tmin` and `tmax` (16 lanes per child box on AVX-512, two
//! halves of 8 on AVX2), so rays
//! of any direction signs share a packet and diverging rays cost no false
//! entries. A child is entered if any live ray hits its box; it is pushed
//! with the mask of those rays, and rays that have since been found occluded
//! are dropped from it when it is popped. Leaves test only the rays of the
//! mask: 16 lanes per triangle ([`WideBvh::leaf16`]) for the rays that share
//! a watertight-test axis permutation, the rest one by one.

use super::*;

/// A packet's per-ray rows for the node test, with each ray's `tmax` and
/// per axis the lanes whose direction is negative (bit `j`: ray `j`).
struct Lanes<'p, 'a> {
    p: &'p Packet<'a>,
    tmax: [f32; PACKET],
    neg: [u32; 3],
}

/// The children of `n` whose box the live rays (`live`, bit per ray) enter
/// within their own `[tmin, tmax]`: bit `i` of the result if any does, and
/// the rays in `hits[i]`. The single-ray test's operations per ray (near
/// and far plane picked by the ray's direction signs, the same `max`/`min`
/// and the same far-plane margin), so each ray gets the single-ray mask.
#[allow(clippy::needless_range_loop)] // lane loops
#[inline(always)]
fn node_test_portable(n: &Node8, l: &Lanes, live: u32, hits: &mut [u32; 8]) -> u32 {
    let p = l.p;
    let mut any = 0;
    for i in 0..8 {
        let mut m = 0;
        for j in Bits(live) {
            let mut t0 = p.tmin[j];
            let mut t1 = l.tmax[j];
            for a in 0..3 {
                let neg = (l.neg[a] >> j) & 1;
                let (bn, bf) = (n.bounds[2 * a + neg as usize][i], n.bounds[2 * a + 1 - neg as usize][i]);
                let tn = (bn - p.o[a][j]) * p.rdir[a][j];
                let tf = (bf - p.o[a][j]) * p.rdir[a][j];
                t0 = if tn > t0 { tn } else { t0 };
                t1 = if tf < t1 { tf } else { t1 };
            }
            m |= ((t0 <= t1 * ROBUST_FAR) as u32) << j;
        }
        hits[i] = m;
        any |= ((m != 0) as u32) << i;
    }
    any
}

/// [`node_test_portable`] with 16 rays per child box in AVX-512 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
#[allow(clippy::needless_range_loop)] // lane loops
unsafe fn node_test_avx512(n: &Node8, l: &Lanes, live: u32, hits: &mut [u32; 8]) -> u32 {
    use std::arch::x86_64::*;
    let p = l.p;
    // SAFETY: every row is 16 floats; AVX-512F is enabled.
    unsafe {
        let ld = |a: &[f32; PACKET]| _mm512_loadu_ps(a.as_ptr());
        let (o, r) =
            ([ld(&p.o[0]), ld(&p.o[1]), ld(&p.o[2])], [ld(&p.rdir[0]), ld(&p.rdir[1]), ld(&p.rdir[2])]);
        let (tmin, tmax) = (ld(&p.tmin), ld(&l.tmax));
        let far = _mm512_set1_ps(ROBUST_FAR);
        let mut any = 0;
        for i in 0..8 {
            // Empty child lanes (inverted boxes) are missed by every ray.
            if n.bounds[0][i] > n.bounds[1][i] {
                hits[i] = 0;
                continue;
            }
            let slab = |a: usize| {
                let lo = _mm512_mul_ps(_mm512_sub_ps(_mm512_set1_ps(n.bounds[2 * a][i]), o[a]), r[a]);
                let hi = _mm512_mul_ps(_mm512_sub_ps(_mm512_set1_ps(n.bounds[2 * a + 1][i]), o[a]), r[a]);
                let k = l.neg[a] as __mmask16;
                (_mm512_mask_blend_ps(k, lo, hi), _mm512_mask_blend_ps(k, hi, lo))
            };
            let (nx, fx) = slab(0);
            let (ny, fy) = slab(1);
            let (nz, fz) = slab(2);
            let t0 = _mm512_max_ps(_mm512_max_ps(nx, ny), _mm512_max_ps(nz, tmin));
            let t1 = _mm512_min_ps(_mm512_min_ps(fx, fy), _mm512_min_ps(fz, tmax));
            let m =
                _mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(live as __mmask16, t0, _mm512_mul_ps(t1, far)) as u32;
            hits[i] = m;
            any |= ((m != 0) as u32) << i;
        }
        any
    }
}

/// [`node_test_portable`] on AVX2: per 8-ray half of the packet (a half
/// without live rays is skipped), each non-empty child box against its 8
/// rays, with the rays' rows in registers (origin, reciprocal direction,
/// `tmin`, `tmax`: 8 ymm) and the box planes broadcast. The near and far
/// distances per axis are the `min` and `max` of the two planes' products
/// instead of a select by the direction's sign: for a non-empty box
/// (`lo <= hi`), `lo - o <= hi - o` after rounding and the product with `r`
/// is monotone, so the smaller product is the one the sign selects (equal
/// values where they tie, so the same comparisons and the same mask).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
unsafe fn node_test_avx2(n: &Node8, l: &Lanes, live: u32, hits: &mut [u32; 8]) -> u32 {
    use std::arch::x86_64::*;
    let p = l.p;
    // SAFETY: every row is 16 floats, read as two halves of 8; `Node8` is
    // 64-byte aligned and each bounds row is 8 floats; AVX2 is enabled.
    unsafe {
        let rows = n.bounds.as_ptr() as *const f32;
        // The children with a box (`Node8::live`). The `& 0xff` tells LLVM
        // that `i < 8` below: without it each child paid bounds checks on
        // `hits[i]` (closest-hit kernel +0.47% instructions on the render,
        // callgrind 32², 16 spp, where the movemask this replaces gave the
        // range).
        let valid = n.live & 0xff;
        *hits = [0; 8];
        let far = _mm256_set1_ps(ROBUST_FAR);
        for h in 0..2 {
            let lm = (live >> (8 * h)) & 0xff;
            if lm == 0 {
                continue;
            }
            let ld = |a: &[f32; PACKET]| _mm256_loadu_ps(a.as_ptr().add(8 * h));
            let (o, r) =
                ([ld(&p.o[0]), ld(&p.o[1]), ld(&p.o[2])], [ld(&p.rdir[0]), ld(&p.rdir[1]), ld(&p.rdir[2])]);
            let (tmin, tmax) = (ld(&p.tmin), ld(&l.tmax));
            for i in Bits(valid) {
                let (t0, t1) = slabs8(rows, i, &o, &r, tmin, tmax);
                let m = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t0, _mm256_mul_ps(t1, far))) as u32;
                hits[i] |= (m & lm) << (8 * h);
            }
        }
        let mut any = 0;
        for (i, &m) in hits.iter().enumerate() {
            any |= ((m != 0) as u32) << i;
        }
        any
    }
}

/// Entry and exit distances (`t0`, `t1`) of 8 rays (rows `o`, `r`, `tmin`,
/// `tmax`) through child box `i` of the node whose bounds rows start at
/// `rows` (a non-empty box): the per-axis near and far products as the
/// `min` and `max` of the two planes' (see [`node_test_avx2`]). Shared by
/// the occlusion and the closest-hit per-ray packets.
///
/// # Safety
/// AVX2; `rows` points at a `Node8`'s bounds (6 rows of 8 floats).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
#[inline]
pub(super) unsafe fn slabs8(
    rows: *const f32,
    i: usize,
    o: &[std::arch::x86_64::__m256; 3],
    r: &[std::arch::x86_64::__m256; 3],
    tmin: std::arch::x86_64::__m256,
    tmax: std::arch::x86_64::__m256,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    // SAFETY: the caller's contract; `i < 8`.
    unsafe {
        let slab = |a: usize| {
            let lo = _mm256_set1_ps(*rows.add(16 * a + i));
            let hi = _mm256_set1_ps(*rows.add(16 * a + 8 + i));
            let lo = _mm256_mul_ps(_mm256_sub_ps(lo, o[a]), r[a]);
            let hi = _mm256_mul_ps(_mm256_sub_ps(hi, o[a]), r[a]);
            (_mm256_min_ps(lo, hi), _mm256_max_ps(lo, hi))
        };
        let (nx, fx) = slab(0);
        let (ny, fy) = slab(1);
        let (nz, fz) = slab(2);
        let t0 = _mm256_max_ps(_mm256_max_ps(nx, ny), _mm256_max_ps(nz, tmin));
        let t1 = _mm256_min_ps(_mm256_min_ps(fx, fy), _mm256_min_ps(fz, tmax));
        (t0, t1)
    }
}

/// Packets entering an inner node with at most this many live rays trace
/// them one by one through its subtree (Embree's hybrid switch). Same-run
/// ratios to `rtcOccluded16` on the bench's shadow rays, medians of 2-4
/// interleaved rounds: 0 (never) B 0.75, C 0.76, T 0.73, K 1.04; 2: B 0.83,
/// C 0.88, T 0.91, K 1.10; 4: B 0.82-0.84, C 0.88-1.01, T 0.92-0.97, K 1.33-1.35;
/// 7: B 0.85, C 0.84, T 0.88, K 1.21; 3 and 5 within noise of 4. Leaves
/// take `leaf16` from [`LEAF16_MIN_RAYS`] rays of one permutation; 2, 5 and
/// never (5 rounds) were within noise of 3 (B 0.83-0.89, C 0.83-0.88, T 0.90-0.92).
/// Re-tuned on A and B (3 interleaved rounds, `ours16`/`rtcOccluded16`):
/// 2: A 1.01, B 0.94; 4: A 0.99, B 0.97; 6: A 0.97, B 0.96; 8: A 0.94,
/// B 0.96 (within noise); 0 (never) A 0.88, 16 (every ray alone) A 0.76.
/// Also dropped: the leaf's ranges decoded once for the rays tested one by
/// one (as `hybrid_closest` does): this kernel +1.1% instructions on the
/// render (callgrind 32², 16 spp, 5.95 -> 6.01 M).
const SINGLE_MAX: u32 = 4;

impl WideBvh {
    /// Occlusion of up to [`PACKET`] rays of any directions (`out[j]` for
    /// `rays[j]`), the same as [`WideBvh::occluded`] per ray: the per-ray
    /// packet traversal on AVX2 and AVX-512, the single-ray kernel otherwise.
    pub fn occluded_scattered(&self, rays: &[Ray], out: &mut [bool]) {
        if self.avx2 {
            self.occluded_hybrid(rays, out);
        } else {
            for (r, o) in rays.iter().zip(out.iter_mut()) {
                *o = self.occluded(r);
            }
        }
    }

    /// The per-ray packet traversal for occlusion, on every SIMD level (the
    /// portable node test without AVX-512).
    #[allow(clippy::needless_range_loop)] // lane loops
    fn occluded_hybrid(&self, rays: &[Ray], out: &mut [bool]) {
        assert!(rays.len() <= PACKET && out.len() == rays.len());
        if self.nodes.is_empty() || rays.is_empty() {
            out.fill(false);
            return;
        }
        let p = Packet::make_with(rays, self.avx2, self.avx512, true).expect("any signs");
        let mut neg = [0u32; 3];
        for a in 0..3 {
            for j in 0..rays.len() {
                neg[a] |= ((p.rdir[a][j] < 0.0) as u32) << j;
            }
        }
        let l = Lanes {
            p: &p,
            tmax: std::array::from_fn(|j| rays.get(j).map_or(f32::NEG_INFINITY, |r| r.tmax)),
            neg,
        };
        let occ = self.with_stack(|stack| {
            #[cfg(target_arch = "x86_64")]
            if self.avx512 {
                // SAFETY: the CPU has AVX-512F (checked at build).
                return unsafe { self.hybrid_avx512(&l, stack) };
            }
            #[cfg(target_arch = "x86_64")]
            if self.avx2 {
                // SAFETY: the CPU has AVX2 and POPCNT (checked at build).
                return unsafe { self.hybrid_avx2(&l, stack) };
            }
            self.hybrid_generic(&l, stack, node_test_portable, |r| *r, test_node_portable)
        });
        for (j, o) in out.iter_mut().enumerate() {
            *o = occ >> j & 1 == 1;
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f")]
    unsafe fn hybrid_avx512(&self, l: &Lanes, stack: &mut [MaybeUninit<u64>]) -> u32 {
        self.hybrid_generic(
            l,
            stack,
            |n, l, live, h| unsafe { node_test_avx512(n, l, live, h) },
            |r| unsafe { NodeRay::pinned::<false>(r) },
            |n, p, tmax, tn| unsafe { test_node_pre_avx2::<false>(n, p, tmax, tn) },
        )
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn hybrid_avx2(&self, l: &Lanes, stack: &mut [MaybeUninit<u64>]) -> u32 {
        self.hybrid_generic(
            l,
            stack,
            |n, l, live, h| unsafe { node_test_avx2(n, l, live, h) },
            |r| unsafe { NodeRay::pinned::<false>(r) },
            |n, p, tmax, tn| unsafe { test_node_pre_avx2::<false>(n, p, tmax, tn) },
        )
    }

    /// The traversal: stack entries are `ray mask << 32 | child`; children
    /// are entered most rays first, then in node order. Returns the
    /// occluded rays' mask.
    #[inline(always)]
    fn hybrid_generic<P>(
        &self,
        l: &Lanes,
        stack: &mut [MaybeUninit<u64>],
        test: impl Fn(&Node8, &Lanes, u32, &mut [u32; 8]) -> u32,
        single_prep: impl Fn(&RayPre) -> P,
        single: impl Fn(&Node8, &P, f32, &mut [f32; 8]) -> u32,
    ) -> u32 {
        let p = l.p;
        let all = if p.n == PACKET { u32::MAX >> 16 } else { (1u32 << p.n) - 1 };
        let mut active = all;
        // Leaf state: `tmax` and `best` as `leaf16` updates them (an
        // occluded ray gets -inf), single-ray data made on first use.
        let mut tmax = l.tmax;
        let mut best: [Best; PACKET] =
            std::array::from_fn(|j| Best { t: tmax[j], prim: u32::MAX, uv: Vec2::ZERO });
        let mut pre = LazyRayPre::new();
        // Rays per watertight permutation (`kz + 3 * (d[kz] < 0)`), and
        // their shears, made on first use (bit `c` of `have_shear`).
        let mut groups = [0u32; 6];
        if self.avx2 {
            for j in 0..p.n {
                let kz = lane_kz(&p.d, j);
                groups[kz + 3 * (p.d[kz][j] < 0.0) as usize] |= 1 << j;
            }
        }
        let mut shears: [MaybeUninit<PacketShear>; 6] = [const { MaybeUninit::uninit() }; 6];
        let mut have_shear = 0u32;
        let mut hits = [0u32; 8];
        let mut sp = 0usize;
        let (mut cur, mut rays) = (0u32, all);
        loop {
            if cur & LEAF == 0 && rays.count_ones() <= SINGLE_MAX {
                // Few rays left: each finishes the subtree on its own.
                for j in Bits(rays) {
                    let r = pre.get_on(p.rays, j, self.avx2);
                    if self.occluded_generic(cur, r, &mut stack[sp..], &single_prep, &single) {
                        active &= !(1 << j);
                    }
                }
                if active == 0 {
                    return all;
                }
            } else if cur & LEAF == 0 {
                // SAFETY: inner child indices were written by `collapse`.
                let node = unsafe { self.nodes.get_unchecked(cur as usize) };
                let mut mask = test(node, l, rays, &mut hits);
                if mask != 0 {
                    self.prefetch_leaves(node, mask);
                    // The child with the most rays entered first (the
                    // rest pushed in node order). Against entering the
                    // first in node order, ours16 Mrays/s on the bench's
                    // shadow rays (EPYC AVX2, `LOFT_BENCH_CPU=3`, medians
                    // of 5 interleaved rounds): A 3.41 -> 3.81, B 6.36 ->
                    // 6.86, C 8.80 -> 10.57, T 7.19 -> 7.90, K 33.45 ->
                    // 34.76; render callgrind (32², 16 spp) 8.73 -> 8.83 M
                    // in this kernel.
                    let (mut first, mut most) = (0, 0);
                    for i in Bits(mask) {
                        let c = hits[i].count_ones();
                        if c > most {
                            (first, most) = (i, c);
                        }
                    }
                    mask &= !(1 << first);
                    while mask != 0 {
                        let i = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        debug_assert!(sp < stack.len());
                        // SAFETY: `stack_need` bounds the depth (7 per level).
                        unsafe {
                            stack.get_unchecked_mut(sp).write((hits[i] as u64) << 32 | node.child[i] as u64)
                        };
                        sp += 1;
                    }
                    (cur, rays) = (node.child[first], hits[first]);
                    continue;
                }
            } else {
                let mut left = rays;
                #[cfg(target_arch = "x86_64")]
                if self.avx2 && cur & MIXED == 0 && left.count_ones() >= LEAF16_MIN_RAYS.min(LEAF8_MIN_RAYS) {
                    for c in 0..6 {
                        let g = left & groups[c];
                        let g = match self.avx512 {
                            true if g.count_ones() >= LEAF16_MIN_RAYS => g,
                            true => 0,
                            false => halves_with(g, LEAF8_MIN_RAYS),
                        };
                        if g == 0 {
                            continue;
                        }
                        if have_shear & (1 << c) == 0 {
                            let k = permutation(p.rays[g.trailing_zeros() as usize].d);
                            shears[c].write(PacketShear::for_axes(p, k));
                            have_shear |= 1 << c;
                        }
                        // SAFETY: written just above or at an earlier leaf;
                        // the CPU has AVX-512F (checked at build).
                        unsafe {
                            let sh = shears[c].assume_init_ref();
                            if self.avx512 {
                                self.leaf16(cur, p, sh, g, &mut best, &mut tmax, true);
                            } else {
                                self.leaf8(cur, p, sh, g, &mut best, &mut tmax, true);
                            }
                        }
                        left &= !g;
                    }
                }
                for j in Bits(left) {
                    if self.leaf_occluded(cur, pre.get_on(p.rays, j, self.avx2)) {
                        tmax[j] = f32::NEG_INFINITY;
                    }
                }
                for j in Bits(rays) {
                    if tmax[j] == f32::NEG_INFINITY {
                        active &= !(1 << j);
                    }
                }
                if active == 0 {
                    return all;
                }
            }
            loop {
                if sp == 0 {
                    return all & !active;
                }
                sp -= 1;
                // SAFETY: entries below `sp` were written above.
                let k = unsafe { stack.get_unchecked(sp).assume_init() };
                let m = (k >> 32) as u32 & active;
                if m != 0 {
                    (cur, rays) = (k as u32, m);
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

    /// The per-ray packet traversal, with the AVX-512 and the portable node
    /// test, gives every ray the single-ray occlusion: rays of mixed
    /// direction signs and permutations, segments that end before, at and
    /// past the surface (so rays retire mid-packet), rays aimed exactly at
    /// vertices and edge midpoints, and packets of every size.
    #[test]
    fn hybrid_occlusion_matches_single_rays() {
        let prims = bumpy_torus(120, 60);
        let full = WideBvh::build(&prims);
        // On an AVX-512 machine `full` takes the AVX-512 node test; this
        // one the AVX2 test there too.
        let mut avx2 = WideBvh::build(&prims);
        avx2.avx512 = false;
        let mut portable = WideBvh::build(&prims);
        (portable.avx512, portable.avx2) = (false, false);
        let mut s = Sampler::new(7, 0, 0, 0);
        let mut u = |lo: f32, hi: f32| lo + (hi - lo) * s.next_1d();
        let mut rays = Vec::new();
        for (k, w) in prims.windows(8).enumerate().step_by(29) {
            let o = match k % 3 {
                0 => Vec3::new(0.0, 2.2, 2.6),
                1 => Vec3::new(1.0, 0.0, 0.0),
                _ => Vec3::new(u(-2.0, 2.0), u(-2.0, 2.0), u(-2.0, 2.0)),
            };
            for p in w {
                let Primitive::Triangle(p) = *p else { unreachable!() };
                let d = 0.5 * (p[1] + p[2]) - o;
                rays.push(Ray::new(o, p[1] - o, 0.0, u(0.5, 1.5)));
                rays.push(Ray::new(o, d, 0.0, if k % 2 == 0 { 1.0 } else { 1e4 }));
                let d = Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0));
                rays.push(Ray::new(o, d, u(0.0, 0.1), u(0.1, 4.0)));
            }
        }
        let (mut occluded, mut packets) = (0, 0);
        for n in [PACKET, 1, 3, 7, 13] {
            for c in rays.chunks(n) {
                let want: Vec<bool> = c.iter().map(|r| full.occluded(r)).collect();
                for w in [&full, &avx2, &portable] {
                    let mut got = [false; PACKET];
                    w.occluded_hybrid(c, &mut got[..c.len()]);
                    assert_eq!(got[..c.len()], want[..], "{n} rays");
                    let mut got = [false; PACKET];
                    w.occluded_scattered(c, &mut got[..c.len()]);
                    assert_eq!(got[..c.len()], want[..], "{n} rays");
                }
                occluded += want.iter().filter(|&&o| o).count();
                packets += (want.iter().any(|&o| o) && want.iter().any(|&o| !o)) as usize;
            }
        }
        assert!(occluded > rays.len() / 2, "rays should be occluded: {occluded} of {}", rays.len());
        assert!(packets > 100, "too few packets with rays retiring mid-packet: {packets}");
    }

    /// The AVX2 node test gives every live ray the portable test's mask:
    /// random boxes (some empty, some flat, some with a face exactly at a
    /// ray's origin) against rays of mixed signs (some axis-parallel, so
    /// the reciprocal is the clamped ±1e30), with random live masks over
    /// both halves of the packet and packets of every size.
    #[test]
    #[cfg(target_arch = "x86_64")]
    #[allow(clippy::needless_range_loop)] // lane loops
    fn avx2_node_test_matches_the_portable_one() {
        if !has_avx2() {
            return;
        }
        let mut s = Sampler::new(11, 0, 0, 0);
        let mut u = |lo: f32, hi: f32| lo + (hi - lo) * s.next_1d();
        let (mut entered, mut missed) = (0, 0);
        for k in 0..3000 {
            let n = 1 + k % PACKET;
            let mut node = EMPTY_NODE;
            let o0 = Vec3::new(u(-2.0, 2.0), u(-2.0, 2.0), u(-2.0, 2.0));
            let boxes = k % 9;
            for i in 0..boxes {
                for a in 0..3 {
                    let (c, h) = (u(-2.5, 2.5), u(0.0, 1.5));
                    // A face exactly at the first ray's origin; a flat box.
                    let lo = if i == 2 { o0[a] } else { c - h };
                    let hi = if i == 4 && a == 1 { lo } else { lo + 2.0 * h };
                    (node.bounds[2 * a][i], node.bounds[2 * a + 1][i]) = (lo, hi);
                }
            }
            node.live = node.live_mask();
            let rays: Vec<Ray> = (0..n)
                .map(|j| {
                    let o = if j == 0 { o0 } else { Vec3::new(u(-2.0, 2.0), u(-2.0, 2.0), u(-2.0, 2.0)) };
                    // Half the rays aimed at a box's centre.
                    let i = j % 8;
                    let mut d = if j % 2 == 0 && i < boxes {
                        let c = |a: usize| 0.5 * (node.bounds[2 * a][i] + node.bounds[2 * a + 1][i]);
                        Vec3::new(c(0), c(1), c(2)) - o
                    } else {
                        Vec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0))
                    };
                    if j % 5 == 0 {
                        d[j % 3] = if j % 2 == 0 { 0.0 } else { -0.0 };
                    }
                    Ray::new(o, d, u(0.0, 0.5), u(0.5, 6.0))
                })
                .collect();
            let p = Packet::make_with(&rays, true, false, true).expect("any signs");
            let mut neg = [0u32; 3];
            for a in 0..3 {
                for j in 0..n {
                    neg[a] |= ((p.rdir[a][j] < 0.0) as u32) << j;
                }
            }
            let l = Lanes {
                p: &p,
                tmax: std::array::from_fn(|j| rays.get(j).map_or(f32::NEG_INFINITY, |r| r.tmax)),
                neg,
            };
            let all = (1u32 << n) - 1;
            let live = if k % 4 == 0 { all } else { all & (u(0.0, 65536.0) as u32) };
            let (mut want, mut got) = ([0u32; 8], [7u32; 8]);
            let want_any = node_test_portable(&node, &l, live, &mut want);
            // SAFETY: the CPU has AVX2 (checked above).
            let got_any = unsafe { node_test_avx2(&node, &l, live, &mut got) };
            assert_eq!((got_any, got), (want_any, want), "packet {k}, live {live:#x}");
            entered += want.iter().map(|m| m.count_ones()).sum::<u32>();
            missed += (0..8).map(|i| (live & !want[i]).count_ones()).sum::<u32>();
        }
        assert!(entered > 5000 && missed > 5000, "entered {entered}, missed {missed}");
    }
}
