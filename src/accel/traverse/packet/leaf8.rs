//! Packet leaves on AVX2: 8 rays per triangle, one 8-lane half of the
//! packet at a time ([`WideBvh::leaf16`] in AVX2 registers).

use super::*;

/// The rays of `rays` in the 8-ray halves of the packet that hold at least
/// `min` of them (the halves [`WideBvh::leaf8`] tests in lanes).
#[inline(always)]
pub(super) fn halves_with(rays: u32, min: u32) -> u32 {
    let mut g = rays;
    for h in 0..2 {
        if (g >> (8 * h) & 0xff).count_ones() < min {
            g &= !(0xff << (8 * h));
        }
    }
    g
}

impl WideBvh {
    /// [`WideBvh::leaf16`] with 8 rays per triangle in AVX2 lanes: the
    /// triangle-only `leaf` against the rays in `rays` (which share the
    /// axis permutation of `sh`), for each half of the packet holding any of
    /// them. The operations of [`intersect_triangle`] in the same order (no
    /// FMA), so the same bits; lanes with an edge function exactly 0 take
    /// the scalar test, which falls back to double precision there. The
    /// closest hit per ray does not depend on the order of the tests (ties
    /// go to the smaller index, and candidates up to and including the
    /// current hit pass), so the halves may run one after the other.
    /// Closest hits update `best` and `tmax`; with `any`, an occluded ray
    /// gets `t = -inf`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)] // lane loops
    pub(super) fn leaf8(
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
        for h in 0..2 {
            let mut active = (rays >> (8 * h)) & 0xff;
            if active == 0 {
                continue;
            }
            // SAFETY: every row is 16 floats, read as two halves of 8; AVX2
            // is enabled.
            unsafe {
                let ld = |a: &[f32; PACKET]| _mm256_loadu_ps(a.as_ptr().add(8 * h));
                let (ox, oy, oz) = (ld(&p.o[kx]), ld(&p.o[ky]), ld(&p.o[kz]));
                let (sx, sy, sz) = (ld(&sh.s[0]), ld(&sh.s[1]), ld(&sh.s[2]));
                let tmin = ld(&p.tmin);
                let zero = _mm256_setzero_ps();
                // Candidate limits: ties with the current hit pass (closest).
                let mut lim: [f32; 8] = std::array::from_fn(|j| {
                    let j = 8 * h + j;
                    if any { tmax[j] } else { best[j].tmax_incl() }
                });
                for b in &self.tris[ts..ts + tc] {
                    let mut zlanes = [0u32; 4];
                    for l in 0..4 {
                        if b.ids[l] == u32::MAX || active == 0 {
                            continue;
                        }
                        let vert = |v: usize| {
                            let x = _mm256_sub_ps(_mm256_set1_ps(b.p[v][kx][l]), ox);
                            let y = _mm256_sub_ps(_mm256_set1_ps(b.p[v][ky][l]), oy);
                            let z = _mm256_sub_ps(_mm256_set1_ps(b.p[v][kz][l]), oz);
                            (
                                _mm256_sub_ps(x, _mm256_mul_ps(sx, z)),
                                _mm256_sub_ps(y, _mm256_mul_ps(sy, z)),
                                _mm256_mul_ps(sz, z),
                            )
                        };
                        let (ax, ay, az) = vert(0);
                        let (bx, by, bz) = vert(1);
                        let (cx, cy, cz) = vert(2);
                        let u = _mm256_sub_ps(_mm256_mul_ps(cx, by), _mm256_mul_ps(cy, bx));
                        let v = _mm256_sub_ps(_mm256_mul_ps(ax, cy), _mm256_mul_ps(ay, cx));
                        let w = _mm256_sub_ps(_mm256_mul_ps(bx, ay), _mm256_mul_ps(by, ax));
                        let bits = |x: __m256| _mm256_movemask_ps(x) as u32;
                        let eq = |x| _mm256_cmp_ps::<_CMP_EQ_OQ>(x, zero);
                        let ge = |x| _mm256_cmp_ps::<_CMP_GE_OQ>(x, zero);
                        let le = |x| _mm256_cmp_ps::<_CMP_LE_OQ>(x, zero);
                        let zm = bits(_mm256_or_ps(_mm256_or_ps(eq(u), eq(v)), eq(w)));
                        let pos = _mm256_and_ps(_mm256_and_ps(ge(u), ge(v)), ge(w));
                        let neg = _mm256_and_ps(_mm256_and_ps(le(u), le(v)), le(w));
                        zlanes[l] = zm & active;
                        let cand = bits(_mm256_or_ps(pos, neg)) & !zm & active;
                        if cand == 0 {
                            continue;
                        }
                        let det = _mm256_add_ps(_mm256_add_ps(u, v), w);
                        let tsc = _mm256_add_ps(
                            _mm256_add_ps(_mm256_mul_ps(u, az), _mm256_mul_ps(v, bz)),
                            _mm256_mul_ps(w, cz),
                        );
                        let inv = _mm256_div_ps(_mm256_set1_ps(1.0), det);
                        let t = _mm256_mul_ps(tsc, inv);
                        let ok = cand
                            & bits(_mm256_and_ps(
                                _mm256_cmp_ps::<_CMP_NEQ_UQ>(det, zero),
                                _mm256_and_ps(
                                    _mm256_cmp_ps::<_CMP_GE_OQ>(t, tmin),
                                    _mm256_cmp_ps::<_CMP_LT_OQ>(t, _mm256_loadu_ps(lim.as_ptr())),
                                ),
                            ));
                        if ok == 0 {
                            continue;
                        }
                        if any {
                            for j in Bits(ok) {
                                best[8 * h + j].t = f32::NEG_INFINITY;
                                tmax[8 * h + j] = f32::NEG_INFINITY;
                            }
                            active &= !ok;
                            continue;
                        }
                        let mut tt = [0.0f32; 8];
                        let mut b1 = [0.0f32; 8];
                        let mut b2 = [0.0f32; 8];
                        _mm256_storeu_ps(tt.as_mut_ptr(), t);
                        _mm256_storeu_ps(b1.as_mut_ptr(), _mm256_mul_ps(v, inv));
                        _mm256_storeu_ps(b2.as_mut_ptr(), _mm256_mul_ps(w, inv));
                        for j in Bits(ok) {
                            let r = 8 * h + j;
                            if best[r].beaten_by(tt[j], b.ids[l]) {
                                best[r] = Best { t: tt[j], prim: b.ids[l], uv: Vec2::new(b1[j], b2[j]) };
                                tmax[r] = tt[j];
                                lim[j] = best[r].tmax_incl();
                            }
                        }
                    }
                    // Lanes with an edge function exactly 0: the scalar test.
                    for (l, &z) in zlanes.iter().enumerate() {
                        for j in Bits(z & active) {
                            let r = 8 * h + j;
                            let ray = Ray { tmax: lim[j], ..p.rays[r] };
                            let shear = RayShear::new(&p.rays[r]);
                            let Some((t, uv)) = intersect_triangle(&ray, &shear, &b.vertices(l)) else {
                                continue;
                            };
                            if any {
                                best[r].t = f32::NEG_INFINITY;
                                tmax[r] = f32::NEG_INFINITY;
                                active &= !(1 << j);
                            } else if best[r].beaten_by(t, b.ids[l]) {
                                best[r] = Best { t, prim: b.ids[l], uv };
                                tmax[r] = t;
                                lim[j] = best[r].tmax_incl();
                            }
                        }
                    }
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

    /// `leaf8` gives every ray of the mask the single-ray leaf test's hit
    /// (t, prim and barycentric bits; occlusion with `any`): rays aimed
    /// exactly at the leaf's vertices and edge midpoints (edge functions
    /// of 0, so the scalar fallback) and at random points, segments that
    /// end before and past the surface (so rays retire mid-packet), every
    /// packet size and random ray masks over both halves, and a second
    /// leaf after the first (hits carried over, ties between leaves).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn leaf8_matches_the_single_ray_leaf_test() {
        if !has_avx2() {
            return;
        }
        let w = WideBvh::build(&bumpy_torus(60, 30));
        let leaves: Vec<u32> = w
            .nodes
            .iter()
            .flat_map(|n| n.child)
            .filter(|&c| c & LEAF != 0 && c & MIXED == 0 && c != 0)
            .collect();
        let mut s = Sampler::new(13, 0, 0, 0);
        let mut u = |lo: f32, hi: f32| lo + (hi - lo) * s.next_1d();
        let (mut hits, mut scalar, mut checked) = (0, 0, 0);
        for (k, pair) in leaves.windows(2).enumerate().step_by(3) {
            let n = 1 + k % PACKET;
            let (ts, tc, _, _) = w.leaf_ranges(pair[0]);
            let tris: Vec<[Vec3; 3]> = w.tris[ts..ts + tc]
                .iter()
                .flat_map(|b| (0..4).filter(|&l| b.ids[l] != u32::MAX).map(|l| b.vertices(l)))
                .collect();
            let o = Vec3::new(u(-3.0, 3.0), u(-3.0, 3.0), u(-3.0, 3.0));
            let rays: Vec<Ray> = (0..n)
                .map(|j| {
                    let t = tris[j % tris.len()];
                    let aim = match j % 4 {
                        0 => t[j % 3],
                        1 => 0.5 * (t[0] + t[1]),
                        _ => t[0] + u(0.0, 0.5) * (t[1] - t[0]) + u(0.0, 0.5) * (t[2] - t[0]),
                    };
                    let o = if j % 3 == 2 { o + Vec3::new(u(-0.3, 0.3), u(-0.3, 0.3), 0.0) } else { o };
                    Ray::new(o, aim - o, u(0.0, 0.2), if j % 5 == 0 { u(0.5, 1.0) } else { u(1.0, 3.0) })
                })
                .collect();
            let p = Packet::make_with(&rays, true, false, true).expect("any signs");
            let k0 = permutation(rays[0].d);
            let same: u32 = (0..n).filter(|&j| permutation(rays[j].d) == k0).map(|j| 1 << j).sum();
            let mask = if k % 3 == 0 { same } else { same & (u(0.0, 65536.0) as u32 | 1) };
            let sh = PacketShear::for_axes(&p, k0);
            for any in [false, true] {
                let mut best: [Best; PACKET] = std::array::from_fn(|j| Best {
                    t: rays.get(j).map_or(f32::NEG_INFINITY, |r| r.tmax),
                    prim: u32::MAX,
                    uv: Vec2::ZERO,
                });
                let mut tmax: [f32; PACKET] = std::array::from_fn(|j| best[j].t);
                for &leaf in pair {
                    // SAFETY: the CPU has AVX2 (checked above).
                    unsafe { w.leaf8(leaf, &p, &sh, mask, &mut best, &mut tmax, any) };
                }
                for j in Bits(mask) {
                    let r = RayPre::new(&rays[j]);
                    if any {
                        let want = pair.iter().any(|&leaf| w.leaf_occluded(leaf, &r));
                        assert_eq!(best[j].t == f32::NEG_INFINITY, want, "packet {k}, ray {j}");
                        assert_eq!(tmax[j] == f32::NEG_INFINITY, want, "packet {k}, ray {j}");
                        hits += want as usize;
                    } else {
                        let mut want = Best { t: rays[j].tmax, prim: u32::MAX, uv: Vec2::ZERO };
                        for &leaf in pair {
                            w.leaf_closest(leaf, &r, &mut want);
                        }
                        let key = |b: &Best| (b.t.to_bits(), b.prim, b.uv.x.to_bits(), b.uv.y.to_bits());
                        assert_eq!(key(&best[j]), key(&want), "packet {k}, ray {j}");
                        assert_eq!(tmax[j].to_bits(), want.t.to_bits(), "packet {k}, ray {j}");
                        scalar += (want.prim != u32::MAX && (want.uv.x == 0.0 || want.uv.y == 0.0)) as usize;
                    }
                    checked += 1;
                }
                for j in Bits(!mask & ((1 << n) - 1)) {
                    assert_eq!(best[j].prim, u32::MAX, "ray {j} is not in the mask");
                    assert_eq!(tmax[j], rays[j].tmax, "ray {j} is not in the mask");
                }
            }
        }
        eprintln!("checked {checked}, occluded {hits}, at vertices and edges {scalar}");
        assert!(checked > 2000, "too few rays checked: {checked}");
        assert!(hits > checked / 8, "too few occluded rays: {hits} of {checked}");
        assert!(scalar > 20, "too few hits at vertices and edges: {scalar}");
    }
}
