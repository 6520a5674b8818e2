//! Watertight ray–triangle intersection after Woop, Benthin & Wald,
//! "Watertight Ray/Triangle Intersection", JCGT 2(1), 2013.
//!
//! A ray through a shared edge or vertex hits exactly one of the triangles
//! sharing it (or both, never neither); the barycentrics are exact in sign.

use crate::math::{Ray, Vec2, Vec3};

/// Per-ray precomputation: the axis permutation and shear. The origin is
/// not kept here: [`intersect_triangle`] reads it from the ray it is given,
/// which has the origin and direction of the ray the shear was made for
/// (the traversal's per-ray data held the origin three times).
#[derive(Clone, Copy, Debug)]
pub struct RayShear {
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl RayShear {
    #[inline(always)]
    pub fn new(ray: &Ray) -> Self {
        let [kx, ky, kz] = permutation(ray.d);
        // Indices masked into a 4-array: no bounds checks (they are < 3).
        let d = ray.d.extend(0.0).to_array();
        let dz = d[kz & 3];
        RayShear { kx, ky, kz, sx: d[kx & 3] / dz, sy: d[ky & 3] / dz, sz: 1.0 / dz }
    }

    /// [`RayShear::new`] in SSE/AVX lanes, with the same bits: the shear's
    /// three divisions as one 4-lane division (IEEE division rounds each
    /// lane as the scalar one), `d` permuted by `vpermilps` with an index
    /// row from a table of the six permutations, instead of stored and
    /// read back at runtime indices.
    ///
    /// # Safety
    /// The CPU has AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[inline]
    pub unsafe fn new_avx(ray: &Ray) -> Self {
        use std::arch::x86_64::*;
        /// `[kx, ky, kz, kz]` for `2 kz + (d[kz] < 0)`, as in [`permutation`].
        static PERM: [[u32; 4]; 6] =
            [[1, 2, 0, 0], [2, 1, 0, 0], [2, 0, 1, 1], [0, 2, 1, 1], [0, 1, 2, 2], [1, 0, 2, 2]];
        let d = ray.d;
        // As in `permutation` (same comparisons, so the same ties and NaNs).
        let ad = d.abs();
        let x_max = ((ad.x > ad.y) & (ad.x > ad.z)) as usize;
        let y_gt_z = (ad.y > ad.z) as usize;
        let kz = (1 - x_max) * (2 - y_gt_z);
        // SAFETY: the caller's CPU has AVX; `PERM` rows are 16 bytes.
        unsafe {
            let d4 = _mm_setr_ps(d.x, d.y, d.z, 0.0);
            let neg = (_mm_movemask_ps(_mm_cmplt_ps(d4, _mm_setzero_ps())) as usize >> kz) & 1;
            let k = PERM.get_unchecked(2 * kz + neg);
            let dp = _mm_permutevar_ps(d4, _mm_loadu_si128(k.as_ptr() as *const __m128i));
            // [d[kx], d[ky], 1, d[kz]] / d[kz].
            let s =
                _mm_div_ps(_mm_blend_ps::<0b0100>(dp, _mm_set1_ps(1.0)), _mm_permute_ps::<0b1010_1010>(dp));
            let mut sa = [0.0f32; 4];
            _mm_storeu_ps(sa.as_mut_ptr(), s);
            RayShear {
                kx: k[0] as usize,
                ky: k[1] as usize,
                kz: k[2] as usize,
                sx: sa[0],
                sy: sa[1],
                sz: sa[2],
            }
        }
    }

    /// The axis permutation `[kx, ky, kz]` and the shear `[sx, sy, sz]`, for
    /// SIMD versions of [`intersect_triangle`] that must round identically.
    #[inline(always)]
    pub fn axes(&self) -> ([usize; 3], [f32; 3]) {
        ([self.kx, self.ky, self.kz], [self.sx, self.sy, self.sz])
    }
}

/// The axis permutation `[kx, ky, kz]` of [`RayShear`] for direction `d`:
/// the largest |d| component becomes z (ties go to the later axis, as in
/// `if x > y { if x > z {x} else {z} } else if y > z {y} else {z}`), and x,
/// y are swapped when it is negative, to keep the winding of triangles.
///
/// Written as integer arithmetic on comparison bits rather than branches:
/// for incoherent rays (diffuse bounces) the branches are coin flips, and
/// every traced ray makes this permutation once.
#[inline(always)]
pub fn permutation(d: Vec3) -> [usize; 3] {
    let ad = d.abs();
    let x_max = ((ad.x > ad.y) & (ad.x > ad.z)) as usize;
    let y_gt_z = (ad.y > ad.z) as usize;
    // x largest: 0; else y over z: 1; else 2 (if x > y but not x > z, then
    // z ≥ x > y, so `y_gt_z` is 0 there).
    let kz = (1 - x_max) * (2 - y_gt_z);
    let kx = if kz == 2 { 0 } else { kz + 1 };
    let ky = if kz == 0 { 2 } else { kz - 1 };
    let neg = (d.extend(0.0).to_array()[kz & 3] < 0.0) as usize;
    // Swap kx and ky when d[kz] < 0.
    let swap = (kx ^ ky) * neg;
    [kx ^ swap, ky ^ swap, kz]
}

/// Intersects the ray with triangle `(p0, p1, p2)`.
///
/// Returns `(t, (b1, b2))` with `p = (1 - b1 - b2) p0 + b1 p1 + b2 p2` when
/// the hit lies in `[tmin, tmax)`. Both faces are hit (no culling). `s` is
/// the shear of a ray with `ray`'s origin and direction (`tmin`, `tmax` may
/// differ).
#[inline]
pub fn intersect_triangle(ray: &Ray, s: &RayShear, p: &[Vec3; 3]) -> Option<(f32, Vec2)> {
    let a = p[0] - ray.o;
    let b = p[1] - ray.o;
    let c = p[2] - ray.o;
    // Shear and scale the vertices.
    let ax = a[s.kx] - s.sx * a[s.kz];
    let ay = a[s.ky] - s.sy * a[s.kz];
    let bx = b[s.kx] - s.sx * b[s.kz];
    let by = b[s.ky] - s.sy * b[s.kz];
    let cx = c[s.kx] - s.sx * c[s.kz];
    let cy = c[s.ky] - s.sy * c[s.kz];
    // Scaled barycentrics (edge functions).
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    // Fall back to double precision when an edge function is exactly zero.
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let (cxd, cyd, bxd, byd, axd, ayd) =
            (cx as f64, cy as f64, bx as f64, by as f64, ax as f64, ay as f64);
        u = (cxd * byd - cyd * bxd) as f32;
        v = (axd * cyd - ayd * cxd) as f32;
        w = (bxd * ayd - byd * axd) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let az = s.sz * a[s.kz];
    let bz = s.sz * b[s.kz];
    let cz = s.sz * c[s.kz];
    let t_scaled = u * az + v * bz + w * cz;
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;
    if !(t >= ray.tmin && t < ray.tmax) {
        return None;
    }
    Some((t, Vec2::new(v * inv_det, w * inv_det)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The permutation as first written, with branches.
    fn permutation_branchy(d: Vec3) -> [usize; 3] {
        let ad = d.abs();
        let kz = if ad.x > ad.y {
            if ad.x > ad.z { 0 } else { 2 }
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        if d[kz] < 0.0 { [ky, kx, kz] } else { [kx, ky, kz] }
    }

    /// Every sign pattern and every tie among |x|, |y|, |z| (including
    /// zeros, negative zeros and NaN) against the branchy definition.
    #[test]
    fn branch_free_permutation_matches_the_branchy_one() {
        let vals = [0.0f32, -0.0, 0.5, -0.5, 1.0, -1.0, 2.0, -2.0, f32::NAN, f32::INFINITY];
        for &x in &vals {
            for &y in &vals {
                for &z in &vals {
                    let d = Vec3::new(x, y, z);
                    assert_eq!(permutation(d), permutation_branchy(d), "{d:?}");
                }
            }
        }
    }

    /// `RayShear::new_avx` gives `RayShear::new`'s axes and bits, for every
    /// sign pattern and tie (zeros, negative zeros, tiny, NaN, infinite).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx_shear_matches_the_scalar_one() {
        if !std::arch::is_x86_feature_detected!("avx") {
            return;
        }
        let vals = [0.0f32, -0.0, 1e-38, 0.3, -0.3, 1.0, -1.0, 3.7, -3.7, f32::NAN, f32::INFINITY];
        let key = |s: &RayShear| {
            let (k, f) = s.axes();
            (k, f.map(f32::to_bits))
        };
        for &x in &vals {
            for &y in &vals {
                for &z in &vals {
                    let ray =
                        Ray { o: Vec3::new(0.5, -2.0, 7.0), d: Vec3::new(x, y, z), tmin: 0.0, tmax: 1.0 };
                    // SAFETY: checked above.
                    let v = unsafe { RayShear::new_avx(&ray) };
                    assert_eq!(key(&v), key(&RayShear::new(&ray)), "{:?}", ray.d);
                }
            }
        }
    }

    fn hit(ray: &Ray, p: &[Vec3; 3]) -> Option<(f32, Vec2)> {
        intersect_triangle(ray, &RayShear::new(ray), p)
    }

    #[test]
    fn hits_inside_with_barycentrics() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let ray = Ray::new(Vec3::new(0.25, 0.5, 1.0), -Vec3::Z, 0.0, f32::INFINITY);
        let (t, b) = hit(&ray, &tri).unwrap();
        assert!((t - 1.0).abs() < 1e-6);
        assert!((b - Vec2::new(0.25, 0.5)).length() < 1e-6);
        // Back face too.
        let ray = Ray::new(Vec3::new(0.25, 0.5, -1.0), Vec3::Z, 0.0, f32::INFINITY);
        assert!(hit(&ray, &tri).is_some());
        // Outside.
        let ray = Ray::new(Vec3::new(0.75, 0.5, 1.0), -Vec3::Z, 0.0, f32::INFINITY);
        assert!(hit(&ray, &tri).is_none());
        // Behind tmax.
        let ray = Ray::new(Vec3::new(0.25, 0.5, 1.0), -Vec3::Z, 0.0, 0.5);
        assert!(hit(&ray, &tri).is_none());
    }

    #[test]
    fn ray_through_shared_edge_hits_exactly_one_side() {
        // A quad split along its diagonal; rays aimed exactly at the diagonal
        // and at the shared vertices must never fall through.
        let q = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let t0 = [q[0], q[1], q[2]];
        let t1 = [q[0], q[2], q[3]];
        let mut misses = 0;
        for i in 0..=1000 {
            let s = i as f32 / 1000.0;
            let target = Vec3::new(s, s, 0.0);
            let o = Vec3::new(0.3, -0.7, 2.0);
            let ray = Ray::new(o, target - o, 0.0, f32::INFINITY);
            let n = hit(&ray, &t0).is_some() as u32 + hit(&ray, &t1).is_some() as u32;
            if n == 0 {
                misses += 1;
            }
        }
        assert_eq!(misses, 0);
    }
}
