//! Emitters with Mitsuba 3's units: `area`, `constant` and `envmap`
//! radiance in W m^-2 sr^-1, `point` intensity in W sr^-1, `directional`
//! irradiance in W m^-2.
//!
//! [`Emitter`] is the record the scene declares; [`Lights`] is the
//! render-time form with sampling distributions (uniform choice between
//! emitters, as Mitsuba's default `sampling_weight`).

use std::sync::Arc;

use crate::math::{Mat3, Vec2, Vec3};
use crate::render::texture::{Bitmap, Texture};

/// An emitter as the scene declares it.
#[derive(Clone, Debug, PartialEq)]
pub enum Emitter {
    /// Emits `radiance` from the +normal side of shape `shape`.
    Area {
        shape: u32,
        radiance: Texture,
    },
    Point {
        position: Vec3,
        intensity: Vec3,
    },
    /// Uniform radiance from every direction at infinity.
    Constant {
        radiance: Vec3,
    },
    /// Lat-long environment map (Mitsuba's mapping: +Y up, u = 0.25 at +X).
    EnvMap {
        image: Arc<Bitmap>,
        scale: f32,
        world_from_local: Mat3,
    },
    /// Parallel light travelling along `direction` (unit).
    Directional {
        direction: Vec3,
        irradiance: Vec3,
    },
}

/// A piecewise-constant 1-D distribution over `n` bins (pbrt-v4 §A.5).
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1d {
    cdf: Vec<f32>,
    total: f32,
}

impl Distribution1d {
    /// From non-negative bin weights; an all-zero input becomes uniform.
    pub fn new(weights: &[f32]) -> Self {
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        let mut acc = 0.0f64;
        cdf.push(0.0);
        for &w in weights {
            acc += w.max(0.0) as f64;
            cdf.push(acc as f32);
        }
        let total = acc as f32;
        if total > 0.0 {
            for c in &mut cdf {
                *c /= total;
            }
        } else {
            let n = weights.len() as f32;
            for (i, c) in cdf.iter_mut().enumerate() {
                *c = i as f32 / n;
            }
        }
        *cdf.last_mut().unwrap() = 1.0;
        Distribution1d { cdf, total }
    }

    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cumulative distribution: `len() + 1` entries from 0 to 1.
    pub fn cdf(&self) -> &[f32] {
        &self.cdf
    }

    /// Sum of the weights given.
    pub fn total(&self) -> f32 {
        self.total
    }

    /// Probability of bin `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        self.cdf[i + 1] - self.cdf[i]
    }

    /// A bin and the position within it, remapped to [0,1).
    #[inline]
    pub fn sample(&self, u: f32) -> (usize, f32) {
        // The cdf is sorted, so the entries `<= u` are a prefix: counting
        // them is the binary search's answer, branch-free for a few bins
        // (an emitter rectangle has two).
        let below = if self.cdf.len() <= 9 {
            self.cdf.iter().filter(|&&c| c <= u).count()
        } else {
            self.cdf.partition_point(|&c| c <= u)
        };
        let i = below.saturating_sub(1).min(self.len() - 1);
        let w = self.pmf(i);
        let r = if w > 0.0 { ((u - self.cdf[i]) / w).clamp(0.0, 1.0 - f32::EPSILON) } else { 0.0 };
        (i, r)
    }
}

/// Importance sampling of a lat-long map by luminance × sin θ over cells
/// between texel centres; a floor of 1% of the mean keeps the density
/// positive wherever the bilinear map may be non-zero.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvSampler {
    rows: Distribution1d,
    cols: Vec<Distribution1d>,
    nu: usize,
    nv: usize,
}

/// Envmap texel coordinates of a local direction (Mitsuba's convention).
pub fn envmap_uv(d: Vec3) -> Vec2 {
    let u = d.x.atan2(-d.z) * (0.5 * std::f32::consts::FRAC_1_PI);
    let u = u - u.floor();
    let v = d.y.clamp(-1.0, 1.0).acos() * std::f32::consts::FRAC_1_PI;
    Vec2::new(u, v)
}

/// The local direction of envmap coordinates (inverse of [`envmap_uv`]).
pub fn envmap_dir(uv: Vec2) -> Vec3 {
    let phi = uv.x * 2.0 * std::f32::consts::PI;
    let theta = uv.y * std::f32::consts::PI;
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    // atan2(x, -z) = phi  =>  x = sin(phi) sin(theta), z = -cos(phi) sin(theta)
    Vec3::new(sp * st, ct, -cp * st)
}

/// Bilinear envmap lookup at (u, v): columns wrap (coordinate u·W − 0.5),
/// rows clamp (coordinate v·(H − 1)), as Mitsuba's envmap.
pub fn envmap_eval(image: &Bitmap, uv: Vec2) -> Vec3 {
    let (w, h) = (image.width as i64, image.height as i64);
    let x = uv.x * w as f32 - 0.5;
    let y = uv.y * (h - 1) as f32;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let t = |dx: i64, dy: i64| image.texel((x0 + dx).rem_euclid(w) as u32, (y0 + dy).clamp(0, h - 1) as u32);
    (t(0, 0) * (1.0 - fx) + t(1, 0) * fx) * (1.0 - fy) + (t(0, 1) * (1.0 - fx) + t(1, 1) * fx) * fy
}

fn luminance(c: Vec3) -> f32 {
    0.212671 * c.x + 0.715160 * c.y + 0.072169 * c.z
}

impl EnvSampler {
    pub fn new(image: &Bitmap) -> Self {
        let (nu, nv) = ((image.width as usize * 2).max(8), (image.height as usize * 2).max(4));
        let mut weights = vec![0.0f32; nu * nv];
        let mut sum = 0.0f64;
        for j in 0..nv {
            for i in 0..nu {
                // Max of the map over the cell, sampled at its corners and centre.
                let mut m = 0.0f32;
                for (a, b) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)] {
                    let uv = Vec2::new((i as f32 + a) / nu as f32, (j as f32 + b) / nv as f32);
                    m = m.max(luminance(envmap_eval(image, uv)).max(envmap_eval(image, uv).max_element()));
                }
                let theta0 = j as f32 / nv as f32 * std::f32::consts::PI;
                let theta1 = (j + 1) as f32 / nv as f32 * std::f32::consts::PI;
                let s = theta0.sin().max(theta1.sin()).max(
                    if theta0 < std::f32::consts::FRAC_PI_2 && theta1 > std::f32::consts::FRAC_PI_2 {
                        1.0
                    } else {
                        0.0
                    },
                );
                weights[j * nu + i] = m * s;
                sum += (m * s) as f64;
            }
        }
        let floor = (sum / (nu * nv) as f64 * 0.01) as f32 + 1e-12;
        for w in &mut weights {
            *w += floor;
        }
        let cols: Vec<Distribution1d> = weights.chunks(nu).map(Distribution1d::new).collect();
        let rows = Distribution1d::new(&cols.iter().map(|c| c.total()).collect::<Vec<_>>());
        EnvSampler { rows, cols, nu, nv }
    }

    /// A point in [0,1]² and its density with respect to (u, v) area.
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (j, fv) = self.rows.sample(u.y);
        let (i, fu) = self.cols[j].sample(u.x);
        let pdf = self.rows.pmf(j) * self.cols[j].pmf(i) * (self.nu * self.nv) as f32;
        (Vec2::new((i as f32 + fu) / self.nu as f32, (j as f32 + fv) / self.nv as f32), pdf)
    }

    /// Density with respect to (u, v) area.
    pub fn pdf(&self, uv: Vec2) -> f32 {
        let i = ((uv.x * self.nu as f32) as usize).min(self.nu - 1);
        let j = ((uv.y * self.nv as f32) as usize).min(self.nv - 1);
        self.rows.pmf(j) * self.cols[j].pmf(i) * (self.nu * self.nv) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counting search for few bins gives the binary search's bins,
    /// including at bin edges and with empty bins; the sampled bins follow
    /// the weights.
    #[test]
    fn few_bin_sampling_matches_the_binary_search() {
        for weights in [&[1.0, 1.0][..], &[0.0, 2.0, 0.0, 1.0], &[3.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.5, 2.0]] {
            let d = Distribution1d::new(weights);
            assert!(d.cdf.len() <= 9, "the counting path");
            let mut edges: Vec<f32> = d.cdf.clone();
            edges.extend((0..1000).map(|k| k as f32 / 1000.0));
            let mut hits = vec![0u32; weights.len()];
            for u in edges.into_iter().filter(|&u| u < 1.0) {
                let i = d.cdf.partition_point(|&c| c <= u).saturating_sub(1).min(d.len() - 1);
                assert_eq!(d.sample(u).0, i, "u = {u}, weights {weights:?}");
                hits[i] += 1;
            }
            let total: f32 = weights.iter().sum();
            for (h, w) in hits.iter().zip(weights) {
                assert!((*h as f32 / 1000.0 - w / total).abs() < 0.01, "{hits:?} vs {weights:?}");
            }
        }
    }

    #[test]
    fn envmap_mapping_matches_mitsuba() {
        // +X at u = 0.25, +Z at 0.5, -X at 0.75, zenith at v = 0.
        assert!((envmap_uv(Vec3::X).x - 0.25).abs() < 1e-6);
        assert!((envmap_uv(Vec3::Z).x - 0.5).abs() < 1e-6);
        assert!((envmap_uv(-Vec3::X).x - 0.75).abs() < 1e-6);
        assert!(envmap_uv(Vec3::Y).y.abs() < 1e-6);
        for d in [Vec3::new(0.3, 0.5, -0.2), Vec3::new(-0.7, -0.1, 0.4)] {
            let d = d.normalize();
            assert!((envmap_dir(envmap_uv(d)) - d).length() < 1e-5);
        }
    }

    #[test]
    fn env_sampler_pdf_matches_sampling_and_integrates_to_one() {
        let mut data = vec![Vec3::splat(0.1); 16 * 8];
        data[3 * 16 + 5] = Vec3::splat(50.0);
        let img = Bitmap { width: 16, height: 8, data };
        let s = EnvSampler::new(&img);
        let n = 64;
        let mut integral = 0.0;
        for j in 0..n {
            for i in 0..n {
                integral += s.pdf(Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32));
            }
        }
        assert!((integral / (n * n) as f32 - 1.0).abs() < 1e-3);
        let mut smp = crate::render::sampler::Sampler::new(0, 0, 0, 0);
        for _ in 0..100 {
            let (uv, pdf) = s.sample(smp.next_2d());
            assert!((s.pdf(uv) - pdf).abs() <= 1e-3 * pdf);
        }
    }
}
