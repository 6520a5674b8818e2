//! The shading step of [`trace_batch`](super::trace_batch) for vertices
//! whose BSDF is diffuse with a constant reflectance (all of a Cornell
//! box), eight vertices at a time: the shadow-ray step (BSDF value and pdf
//! toward the emitter sample, MIS weight, shadow ray, contribution) and
//! the BSDF-sampling step (cosine-weighted direction, throughput,
//! continuation ray). Vertices are stored lane-wise (`[f32; 8]` per
//! coordinate) and every lane does the operations of the one-vertex code
//! (`eval_pdf_diffuse`, `sample_diffuse`, `sample_concentric_disk`,
//! `spawn_ray`, `mis_weight`) in the same order, with selects for its
//! branches and no FMA, so the compiler vectorises the loops and the
//! results are the same bits.

// Lane loops index several arrays by lane; `!(x <= 0.0)` keeps the scalar
// code's tests as written (a NaN passes them).
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use crate::math::{Ray, Vec3};
use crate::render::bsdf::{INV_PI, sin_cos_quarter};
use crate::render::sampler::Sampler8;
use crate::render::world::{EmitterLanes, SurfaceInteraction};

use super::RAY_EPSILON;

/// Lanes per block.
pub(super) const LANES: usize = 8;

/// Eight vertices with a constant diffuse reflectance, lane-wise. Lanes
/// past a block's count hold stale data; their results are not used.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct DiffuseLanes {
    /// The path of each lane.
    pub path: [u32; LANES],
    /// The z coordinate of the direction toward the previous vertex in the
    /// shading frame (`wo.z`; a diffuse BSDF reads nothing else of `wo`).
    pub wo_z: [f32; LANES],
    /// The BSDF sample's 2d random numbers.
    pub u: [[f32; LANES]; 2],
    pub rho: [[f32; LANES]; 3],
    pub p: [[f32; LANES]; 3],
    pub ng: [[f32; LANES]; 3],
    /// The shading frame's `s`, `t` and `n`, 3 coordinates each.
    pub frame: [[f32; LANES]; 9],
    pub throughput: [[f32; LANES]; 3],
    /// The paths' samplers and previous ray directions (not normalised),
    /// gathered with the vertex for the block's random numbers and `wo_z`.
    pub smp: Sampler8,
    pub prev_d: [[f32; LANES]; 3],
    /// The emitter samples of the vertices.
    pub es: EmitterLanes,
}

impl DiffuseLanes {
    /// Writes lane `i`'s vertex from its interaction and throughput
    /// (`path`, `rho`, `wo_z` and `u` are written by the caller).
    #[inline(always)]
    pub fn set(&mut self, i: usize, si: &SurfaceInteraction, throughput: Vec3) {
        for (a, ((q, g), w)) in
            si.p.to_array().into_iter().zip(si.ng.to_array()).zip(throughput.to_array()).enumerate()
        {
            self.p[a][i] = q;
            self.ng[a][i] = g;
            self.throughput[a][i] = w;
        }
        for (k, v) in [si.frame.s, si.frame.t, si.frame.n].into_iter().enumerate() {
            for (a, x) in v.to_array().into_iter().enumerate() {
                self.frame[3 * k + a][i] = x;
            }
        }
    }

    /// `wo_z` from the previous ray's directions `prev_d` and the frame's
    /// normal, as `si.frame.to_local(-d.normalize()).z`.
    #[inline(always)]
    pub fn set_wo_z(&mut self) {
        let d = &self.prev_d;
        for i in 0..LANES {
            let r = 1.0 / ((d[0][i] * d[0][i]) + (d[1][i] * d[1][i]) + (d[2][i] * d[2][i])).sqrt();
            let wo = [-(d[0][i] * r), -(d[1][i] * r), -(d[2][i] * r)];
            self.wo_z[i] =
                (wo[0] * self.frame[6][i]) + (wo[1] * self.frame[7][i]) + (wo[2] * self.frame[8][i]);
        }
    }

    /// `spawn_ray`'s offset scale, lane-wise.
    #[inline(always)]
    fn ray_scale(&self) -> [f32; LANES] {
        let mut scale = [0.0f32; LANES];
        for (i, scale) in scale.iter_mut().enumerate() {
            // Vec3::max_element of |p|: max(max(x, y), z), `a > b ? a : b`.
            let max = |a: f32, b: f32| if a > b { a } else { b };
            let m = max(max(self.p[0][i].abs(), self.p[1][i].abs()), self.p[2][i].abs());
            *scale = RAY_EPSILON * (1.0 + m);
        }
        scale
    }

    /// `spawn_ray`'s origin for direction `d` of each lane.
    #[inline(always)]
    fn ray_origin(&self, scale: &[f32; LANES], d: &[[f32; LANES]; 3]) -> [[f32; LANES]; 3] {
        let mut o = [[0.0f32; LANES]; 3];
        for i in 0..LANES {
            let ng = [self.ng[0][i], self.ng[1][i], self.ng[2][i]];
            let cos = (ng[0] * d[0][i]) + (ng[1] * d[1][i]) + (ng[2] * d[2][i]);
            let front = cos >= 0.0;
            for a in 0..3 {
                let offset = if front { ng[a] * scale[i] } else { -ng[a] * scale[i] };
                o[a][i] = self.p[a][i] + offset;
            }
        }
        o
    }
}

/// What the shadow step gives per lane: whether the lane has a shadow
/// ray, its origin and `tmax` (direction: the emitter sample's `wi`), and
/// the contribution if the ray is unoccluded.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ShadowLanes {
    pub keep: [bool; LANES],
    pub o: [[f32; LANES]; 3],
    pub tmax: [f32; LANES],
    pub value: [[f32; LANES]; 3],
}

/// The shadow step for the lanes of `b` and their emitter samples `es`,
/// as the scalar loop of `trace_batch`: f and pdf of the diffuse BSDF
/// toward `wi` (MIS only for a non-delta emitter), the shadow ray from
/// `spawn_ray` and throughput · f · weight · w.
#[inline(always)]
pub(super) fn shadow8(b: &DiffuseLanes, es: &EmitterLanes, out: &mut ShadowLanes) {
    let EmitterLanes { some, delta, wi, dist, pdf: pdf_e, weight } = es;
    // f, pdf and the MIS weight (eval_pdf_diffuse, mis_weight)
    let scale = b.ray_scale();
    for i in 0..LANES {
        // to_local's z: wi · n
        let cos = (wi[0][i] * b.frame[6][i]) + (wi[1][i] * b.frame[7][i]) + (wi[2][i] * b.frame[8][i]);
        let below = b.wo_z[i] <= 0.0 || cos <= 0.0;
        let mut f = [0.0f32; 3];
        for (a, f) in f.iter_mut().enumerate() {
            *f = if below { 0.0 } else { b.rho[a][i] * (INV_PI * cos) };
        }
        let pdf = if below || delta[i] { 0.0 } else { cos * INV_PI };
        let (a2, b2) = (pdf_e[i] * pdf_e[i], pdf * pdf);
        let mis = a2 / (a2 + b2);
        let w = if delta[i] {
            1.0
        } else if mis.is_finite() {
            mis
        } else {
            0.0
        };
        out.keep[i] = some[i] & ((f[0] != 0.0) | (f[1] != 0.0) | (f[2] != 0.0));
        for a in 0..3 {
            out.value[a][i] = ((b.throughput[a][i] * f[a]) * weight[a][i]) * w;
        }
        out.tmax[i] = if dist[i].is_finite() { (dist[i] - 2.0 * scale[i]).max(0.0) } else { f32::INFINITY };
    }
    out.o = b.ray_origin(&scale, wi);
}

/// What the BSDF-sampling step gives per lane: whether the sample exists
/// (the throughput is updated then), whether the path continues, the new
/// throughput, direction (world), ray origin and pdf.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SampleLanes {
    pub sampled: [bool; LANES],
    pub alive: [bool; LANES],
    pub throughput: [[f32; LANES]; 3],
    pub d: [[f32; LANES]; 3],
    pub o: [[f32; LANES]; 3],
    pub pdf: [f32; LANES],
}

/// The BSDF-sampling step for the lanes of `b`, as `sample_diffuse`
/// (`sample_cosine_hemisphere` on `sample_concentric_disk`), the
/// throughput update and test, `Frame::to_world` and `spawn_ray` of the
/// scalar loop (a diffuse BSDF crosses no interface: eta is unchanged).
#[inline(always)]
pub(super) fn sample8(b: &DiffuseLanes, out: &mut SampleLanes) {
    let scale = b.ray_scale();
    for i in 0..LANES {
        // Concentric disk (Shirley–Chiu), its branches as selects
        let ox = 2.0 * b.u[0][i] - 1.0;
        let oy = 2.0 * b.u[1][i] - 1.0;
        let centre = ox == 0.0 && oy == 0.0;
        let x_major = ox.abs() > oy.abs();
        let (r, num) = if x_major { (ox, oy) } else { (oy, ox) };
        let phi = std::f32::consts::FRAC_PI_4 * (num / r);
        let (sin, cos) = sin_cos_quarter(phi);
        let (dx, dy) = if x_major { (r * cos, r * sin) } else { (r * sin, r * cos) };
        let (dx, dy) = if centre { (0.0, 0.0) } else { (dx, dy) };
        let dz = (1.0 - ((dx * dx) + (dy * dy))).max(0.0).sqrt();
        // sample_diffuse's tests and the throughput
        let sampled = !(b.wo_z[i] <= 0.0) & !(dz <= 0.0);
        let mut t = [0.0f32; 3];
        for (a, t) in t.iter_mut().enumerate() {
            *t = b.throughput[a][i] * b.rho[a][i];
        }
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let finite = t[0].is_finite() & t[1].is_finite() & t[2].is_finite();
        out.sampled[i] = sampled;
        out.alive[i] = sampled & !(max(max(t[0], t[1]), t[2]) <= 0.0) & finite;
        out.pdf[i] = dz * INV_PI;
        for a in 0..3 {
            out.throughput[a][i] = t[a];
            // to_world: s·x + t·y + n·z
            out.d[a][i] = ((b.frame[a][i] * dx) + (b.frame[3 + a][i] * dy)) + (b.frame[6 + a][i] * dz);
        }
    }
    out.o = b.ray_origin(&scale, &out.d);
}

/// Lane `i`'s ray from origin `o`, direction `d` and `tmax` (as
/// `spawn_ray` builds it).
#[inline(always)]
pub(super) fn lane_ray(o: &[[f32; LANES]; 3], d: &[[f32; LANES]; 3], tmax: f32, i: usize) -> (Ray, Vec3) {
    let d = Vec3::new(d[0][i], d[1][i], d[2][i]);
    (Ray::new(Vec3::new(o[0][i], o[1][i], o[2][i]), d, 0.0, tmax), d)
}
