//! BSDFs with Mitsuba 3's parameters and semantics. All directions are in
//! the local shading frame (normal +z), both `wo` and `wi` pointing away
//! from the surface. `wo` points towards the camera (Mitsuba's `si.wi`),
//! `wi` is the sampled or light direction (Mitsuba's `wo`).
//!
//! Conventions (as Mitsuba's `eval`/`sample`):
//! - [`Bsdf::eval`] returns f(wo, wi) · |cos θi|;
//! - [`Bsdf::sample`] returns wi, the weight f·|cos θi| / pdf and the pdf
//!   (in solid angle; for delta lobes the pdf is the discrete lobe
//!   probability and `delta` is set);
//! - opaque BSDFs are one-sided: black when `wo.z <= 0` or `wi.z <= 0`
//!   (use `twosided`), dielectrics are two-sided;
//! - radiance transport: refraction scales by 1/η² (η = η_t/η_i of the
//!   crossing), as Mitsuba's `TransportMode::Radiance`.
//!
//! References: Mitsuba 3 plugin docs (`diffuse`, `conductor`,
//! `roughconductor`, `dielectric`, `thindielectric`, `roughdielectric`,
//! `plastic`, `roughplastic`, `twosided`); Walter et al. 2007 for rough
//! interfaces; Weidlich & Wilkie 2007 for the layered plastic.

use std::sync::{Arc, Mutex, OnceLock};

use crate::math::{Vec2, Vec3};
use crate::render::microfacet::{Distribution, Microfacet, gauss_legendre};
use crate::render::texture::Texture;

/// The closed set of materials.
#[derive(Clone, Debug, PartialEq)]
pub enum Bsdf {
    Diffuse {
        reflectance: Texture,
    },
    /// Smooth conductor; `eta`/`k` per RGB channel (material "none" is
    /// eta = 0, k = 1: a perfect mirror).
    Conductor {
        eta: Vec3,
        k: Vec3,
        specular_reflectance: Texture,
    },
    RoughConductor {
        distribution: Distribution,
        alpha_u: f32,
        alpha_v: f32,
        eta: Vec3,
        k: Vec3,
        specular_reflectance: Texture,
        sample_visible: bool,
    },
    /// Smooth dielectric interface; `eta` = int_ior / ext_ior.
    Dielectric {
        eta: f32,
        specular_reflectance: Texture,
        specular_transmittance: Texture,
    },
    ThinDielectric {
        eta: f32,
        specular_reflectance: Texture,
        specular_transmittance: Texture,
    },
    RoughDielectric {
        distribution: Distribution,
        alpha_u: f32,
        alpha_v: f32,
        eta: f32,
        specular_reflectance: Texture,
        specular_transmittance: Texture,
        sample_visible: bool,
    },
    /// Build with [`Bsdf::plastic`], which derives the sampling weight.
    Plastic {
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
        nonlinear: bool,
        /// Mitsuba's `m_specular_sampling_weight`: mean(specular) /
        /// (mean(diffuse) + mean(specular)).
        specular_sampling_weight: f32,
    },
    /// Build with [`Bsdf::rough_plastic`], which precomputes the tables.
    RoughPlastic {
        distribution: Distribution,
        alpha: f32,
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
        nonlinear: bool,
        sample_visible: bool,
        /// As in [`Bsdf::Plastic`].
        specular_sampling_weight: f32,
        /// Rough-interface transmittance and internal reflectance.
        tables: Arc<RoughPlasticTables>,
    },
    /// `front` on the +normal side, `back` (seen with its own frame
    /// flipped) on the other.
    TwoSided {
        front: Box<Bsdf>,
        back: Box<Bsdf>,
    },
}

/// The result of sampling a BSDF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    pub wi: Vec3,
    /// f · |cos θi| / pdf.
    pub weight: Vec3,
    pub pdf: f32,
    /// The sampled lobe is a Dirac delta (no MIS with light sampling).
    pub delta: bool,
}

impl Default for Bsdf {
    /// Mitsuba's default for a shape without a BSDF: diffuse 0.5.
    fn default() -> Self {
        Bsdf::Diffuse { reflectance: Texture::Constant(Vec3::splat(0.5)) }
    }
}

pub(crate) const INV_PI: f32 = std::f32::consts::FRAC_1_PI;

/// Cosine-weighted hemisphere direction (Malley's method, concentric map).
pub fn sample_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = sample_concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// Shirley–Chiu concentric map from [0,1)^2 to the unit disk.
pub fn sample_concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    // theta = φ or π/2 − φ with φ = π/4 · q, |q| ≤ 1, so cos and sin of
    // theta are those of φ, in order or swapped.
    let (r, phi, swap) = if o.x.abs() > o.y.abs() {
        (o.x, std::f32::consts::FRAC_PI_4 * (o.y / o.x), false)
    } else {
        (o.y, std::f32::consts::FRAC_PI_4 * (o.x / o.y), true)
    };
    let (sin, cos) = sin_cos_quarter(phi);
    if swap { r * Vec2::new(sin, cos) } else { r * Vec2::new(cos, sin) }
}

/// sin and cos of `x` in [−π/4, π/4] by their Taylor polynomials to x⁹
/// and x¹⁰ (truncation below 2e-9, under half an ulp of the results;
/// libm's `sincosf` is a call per diffuse sample).
#[inline(always)]
pub(crate) fn sin_cos_quarter(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let sin =
        x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362880.0)))));
    let cos = 1.0
        + x2 * (-0.5
            + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0 + x2 * (-1.0 / 3628800.0)))));
    (sin, cos)
}

/// The diffuse BSDF's f·|cos θi| = ρ cos θi / π and its cosine-weighted
/// pdf cos θi / π; zero below either horizon.
#[inline]
fn eval_pdf_diffuse(reflectance: &Texture, wo: Vec3, wi: Vec3, uv: Vec2) -> (Vec3, f32) {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return (Vec3::ZERO, 0.0);
    }
    (reflectance.eval(uv) * (INV_PI * wi.z), wi.z * INV_PI)
}

/// The diffuse BSDF's sample: a cosine-weighted direction, weight ρ.
#[inline]
fn sample_diffuse(reflectance: &Texture, wo: Vec3, uv: Vec2, u2: Vec2) -> Option<BsdfSample> {
    if wo.z <= 0.0 {
        return None;
    }
    let wi = sample_cosine_hemisphere(u2);
    if wi.z <= 0.0 {
        return None;
    }
    Some(BsdfSample { wi, weight: reflectance.eval(uv), pdf: wi.z * INV_PI, delta: false })
}

// ---------------------------------------------------------------------------
// Fresnel equations
// ---------------------------------------------------------------------------

/// Unpolarised Fresnel reflectance of a dielectric interface with relative
/// IOR `eta` = η_int/η_ext, for a direction with cosine `cos_theta_i` to
/// the normal (negative: arriving from the inside). Returns
/// `(R, cos θt, η_it, η_ti)`: the transmitted cosine carries the sign
/// opposite to `cos_theta_i`, and is 0 under total internal reflection
/// (where R = 1). Born & Wolf, "Principles of Optics", sec. 1.5.
pub fn fresnel_dielectric(cos_theta_i: f32, eta: f32) -> (f32, f32, f32, f32) {
    let outside = cos_theta_i >= 0.0;
    let (eta_it, eta_ti) = if outside { (eta, 1.0 / eta) } else { (1.0 / eta, eta) };
    // Snell: sin²θt = η_ti² sin²θi
    let cos_t2 = 1.0 - (1.0 - cos_theta_i * cos_theta_i) * eta_ti * eta_ti;
    let ci = cos_theta_i.abs();
    let ct = cos_t2.max(0.0).sqrt();
    let r = if eta == 1.0 {
        0.0
    } else if ci == 0.0 {
        1.0
    } else {
        let a_s = (ci - eta_it * ct) / (ci + eta_it * ct);
        let a_p = (ct - eta_it * ci) / (ct + eta_it * ci);
        0.5 * (a_s * a_s + a_p * a_p)
    };
    let cos_theta_t = if cos_theta_i >= 0.0 { -ct } else { ct };
    (r.min(1.0), cos_theta_t, eta_it, eta_ti)
}

/// Unpolarised Fresnel reflectance of a conductor with complex IOR
/// `eta + i k` per channel, at incidence cosine `cos_theta_i` ≥ 0
/// (Moeller, "Optics", 1988, as used by Mitsuba's `fresnel_conductor`).
pub fn fresnel_conductor(cos_theta_i: f32, eta: Vec3, k: Vec3) -> Vec3 {
    let c2 = cos_theta_i * cos_theta_i;
    let s2 = 1.0 - c2;
    let s4 = s2 * s2;
    let ch = |eta: f32, k: f32| {
        let temp = eta * eta - k * k - s2;
        let a2pb2 = (temp * temp + 4.0 * k * k * eta * eta).max(0.0).sqrt();
        let a = (0.5 * (a2pb2 + temp)).max(0.0).sqrt();
        let t1 = a2pb2 + c2;
        let t2 = 2.0 * cos_theta_i * a;
        let rs = (t1 - t2) / (t1 + t2);
        let t3 = a2pb2 * c2 + s4;
        let t4 = t2 * s2;
        let rp = rs * (t3 - t4) / (t3 + t4);
        0.5 * (rs + rp)
    };
    Vec3::new(ch(eta.x, k.x), ch(eta.y, k.y), ch(eta.z, k.z))
}

/// Hemispherical average of the dielectric Fresnel reflectance, 2∫R(μ)μdμ,
/// by the fits Mitsuba uses: Egan & Hilgeman 1973 for `eta` < 1, d'Eon &
/// Irving 2011 otherwise.
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    let inv = 1.0 / eta;
    if eta < 1.0 {
        0.0636 * inv + eta * (eta * -1.4399 + 0.7099) + 0.6681
    } else {
        // Horner in 1/eta
        let c = [0.919317, -3.4793, 6.75335, -7.80989, 4.98554, -1.36881];
        c.iter().rev().fold(0.0f32, |acc, &ci| acc * inv + ci)
    }
}

/// Mitsuba's `Texture::mean()` in RGB mode: the channel mean of a constant,
/// the average of a checkerboard's two colours, the mean luminance of a
/// bitmap's texels.
pub fn texture_mean(texture: &Texture) -> f32 {
    let mean3 = |c: Vec3| (c.x + c.y + c.z) / 3.0;
    match texture {
        Texture::Constant(c) => mean3(*c),
        Texture::Checkerboard { color0, color1, .. } => 0.5 * (mean3(*color0) + mean3(*color1)),
        Texture::Bitmap { image, .. } => {
            if image.data.is_empty() {
                return 0.0;
            }
            let sum: f64 = image.data.iter().map(|c| luminance(*c) as f64).sum();
            (sum / image.data.len() as f64) as f32
        }
    }
}

/// Linear-sRGB luminance (Rec. 709 Y, Mitsuba's coefficients).
fn luminance(c: Vec3) -> f32 {
    c.x * 0.212671 + c.y * 0.715160 + c.z * 0.072169
}

/// Mirror `w` about the normal +z.
#[inline]
fn reflect_z(w: Vec3) -> Vec3 {
    Vec3::new(-w.x, -w.y, w.z)
}

/// Mirror `w` about the unit vector `m`.
#[inline]
fn reflect_about(w: Vec3, m: Vec3) -> Vec3 {
    2.0 * w.dot(m) * m - w
}

/// Refract `w` through the microfacet `m`, given the signed transmitted
/// cosine and η_ti from [`fresnel_dielectric`]`(w·m, η)`.
#[inline]
fn refract_about(w: Vec3, m: Vec3, cos_theta_t: f32, eta_ti: f32) -> Vec3 {
    m * (w.dot(m) * eta_ti + cos_theta_t) - w * eta_ti
}

// ---------------------------------------------------------------------------
// Rough-interface tables for roughplastic
// ---------------------------------------------------------------------------

/// Number of cosines at which [`RoughPlasticTables`] tabulates
/// transmittance (Mitsuba's `MI_ROUGH_TRANSMITTANCE_RES`).
pub const ROUGH_TRANSMITTANCE_RES: usize = 64;

/// What `roughplastic` needs of its rough dielectric coating, computed as
/// Mitsuba 3 does at construction.
#[derive(Clone, Debug, PartialEq)]
pub struct RoughPlasticTables {
    /// Energy transmitted into the coating (single scattering) for
    /// cos θ = j / (RES − 1), j = 0..RES.
    pub external_transmittance: Vec<f32>,
    /// Cosine-weighted hemispherical reflectance of the coating seen from
    /// inside (relative IOR 1/η).
    pub internal_reflectance: f32,
}

impl RoughPlasticTables {
    /// Tables for an isotropic `distribution` of roughness `alpha` over an
    /// interface of relative IOR `eta` (visible-normal quadrature).
    pub fn new(distribution: Distribution, alpha: f32, eta: f32) -> Self {
        use rayon::prelude::*;
        let md = Microfacet::new(distribution, alpha, alpha, true);
        let n = ROUGH_TRANSMITTANCE_RES;
        let rows: Vec<(f32, f32)> = (0..n)
            .into_par_iter()
            .map(|j| {
                let mu = (j as f32 / (n - 1) as f32).max(1e-6);
                let v = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
                (eval_transmittance(&md, v, eta), eval_reflectance(&md, v, 1.0 / eta) * mu)
            })
            .collect();
        let external_transmittance = rows.iter().map(|r| r.0).collect();
        // Mitsuba: 2 · mean over the cosine grid of R(μ) μ (a Riemann sum of 2∫R μ dμ)
        let internal_reflectance = 2.0 * rows.iter().map(|r| r.1 as f64).sum::<f64>() as f32 / n as f32;
        RoughPlasticTables { external_transmittance, internal_reflectance }
    }

    /// As [`RoughPlasticTables::new`], computed once per process for each
    /// distinct parameter set and shared.
    pub fn shared(distribution: Distribution, alpha: f32, eta: f32) -> Arc<Self> {
        type Entries = Vec<((Distribution, u32, u32), Arc<RoughPlasticTables>)>;
        static CACHE: OnceLock<Mutex<Entries>> = OnceLock::new();
        let key = (distribution, alpha.to_bits(), eta.to_bits());
        let cache = CACHE.get_or_init(Default::default);
        let find = |c: &Entries| c.iter().find(|(k, _)| *k == key).map(|e| e.1.clone());
        if let Some(t) = find(&cache.lock().unwrap_or_else(|e| e.into_inner())) {
            return t;
        }
        // Computed outside the lock; a concurrent duplicate is harmless
        let t = Arc::new(RoughPlasticTables::new(distribution, alpha, eta));
        let mut c = cache.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(existing) = find(&c) {
            return existing;
        }
        c.push((key, t.clone()));
        t
    }

    /// External transmittance at cosine `cos_theta` ∈ [0, 1], linearly
    /// interpolated.
    pub fn transmittance(&self, cos_theta: f32) -> f32 {
        let n = self.external_transmittance.len();
        let x = cos_theta * (n - 1) as f32;
        let i = (x.max(0.0) as usize).min(n - 2);
        let (a, b) = (self.external_transmittance[i], self.external_transmittance[i + 1]);
        a + (b - a) * (x - i as f32)
    }
}

/// Gauss–Legendre order Mitsuba uses for the rough-interface integrals.
fn quadrature_order(eta: f32) -> usize {
    if eta > 1.0 { 32 } else { 128 }
}

/// Single-scattering reflectance of a rough dielectric interface lit from
/// `v` (upper hemisphere): ∫ F(v·m) G1(wr, m) dP_v(m) over visible normals
/// (Mitsuba's `eval_reflectance`).
pub fn eval_reflectance(md: &Microfacet, v: Vec3, eta: f32) -> f32 {
    integrate_visible_normals(md, v, eta, |m| {
        let wr = reflect_about(v, m);
        if wr.z <= 0.0 || v.z <= 0.0 {
            return 0.0;
        }
        fresnel_dielectric(v.dot(m), eta).0 * md.smith_g1(wr, m)
    })
}

/// Single-scattering transmittance of a rough dielectric interface lit
/// from `v`: ∫ (1 − F(v·m)) G1(wt, m) dP_v(m) (Mitsuba's
/// `eval_transmittance`, without the 1/η² radiance factor).
pub fn eval_transmittance(md: &Microfacet, v: Vec3, eta: f32) -> f32 {
    integrate_visible_normals(md, v, eta, |m| {
        let (f, cos_t, _, eta_ti) = fresnel_dielectric(v.dot(m), eta);
        let wt = refract_about(v, m, cos_t, eta_ti);
        if wt.z * v.z >= 0.0 {
            return 0.0;
        }
        (1.0 - f) * md.smith_g1(wt, m)
    })
}

/// ∫ g(m) over the visible-normal distribution of `v`, by a tensor
/// Gauss–Legendre rule on the sampling domain [0,1]².
fn integrate_visible_normals(md: &Microfacet, v: Vec3, eta: f32, g: impl Fn(Vec3) -> f32) -> f32 {
    let (nodes, weights) = gauss_legendre(quadrature_order(eta));
    let mut sum = 0.0f64;
    for (x, wx) in nodes.iter().zip(&weights) {
        for (y, wy) in nodes.iter().zip(&weights) {
            let u = Vec2::new((0.5 * x + 0.5) as f32, (0.5 * y + 0.5) as f32);
            let (m, _) = md.sample(v, u);
            sum += g(m) as f64 * wx * wy * 0.25;
        }
    }
    sum as f32
}

// ---------------------------------------------------------------------------
// The BSDFs
// ---------------------------------------------------------------------------

/// Lobe-selection weight of plastics (Mitsuba's `m_specular_sampling_weight`).
fn specular_sampling_weight(diffuse: &Texture, specular: &Texture) -> f32 {
    let d = texture_mean(diffuse);
    let s = texture_mean(specular);
    if d + s > 0.0 { s / (d + s) } else { 0.5 }
}

impl Bsdf {
    /// Mitsuba's smooth `plastic`.
    pub fn plastic(
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
        nonlinear: bool,
    ) -> Bsdf {
        let specular_sampling_weight = specular_sampling_weight(&diffuse_reflectance, &specular_reflectance);
        Bsdf::Plastic { diffuse_reflectance, specular_reflectance, eta, nonlinear, specular_sampling_weight }
    }

    /// Mitsuba's `roughplastic` (isotropic `alpha`); precomputes the
    /// coating's tables (~0.1 s, once per distinct parameter set).
    pub fn rough_plastic(
        distribution: Distribution,
        alpha: f32,
        diffuse_reflectance: Texture,
        specular_reflectance: Texture,
        eta: f32,
        nonlinear: bool,
        sample_visible: bool,
    ) -> Bsdf {
        let specular_sampling_weight = specular_sampling_weight(&diffuse_reflectance, &specular_reflectance);
        let tables = RoughPlasticTables::shared(distribution, alpha, eta);
        Bsdf::RoughPlastic {
            distribution,
            alpha,
            diffuse_reflectance,
            specular_reflectance,
            eta,
            nonlinear,
            sample_visible,
            specular_sampling_weight,
            tables,
        }
    }

    /// f(wo, wi) · |cos θi| at surface coordinates `uv`.
    pub fn eval(&self, wo: Vec3, wi: Vec3, uv: Vec2) -> Vec3 {
        match self {
            Bsdf::Diffuse { reflectance } => eval_pdf_diffuse(reflectance, wo, wi, uv).0,
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => Vec3::ZERO,
            Bsdf::RoughConductor {
                distribution,
                alpha_u,
                alpha_v,
                eta,
                k,
                specular_reflectance,
                sample_visible,
            } => {
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return Vec3::ZERO;
                }
                let md = Microfacet::new(*distribution, *alpha_u, *alpha_v, *sample_visible);
                let h = (wo + wi).normalize();
                let d = md.eval(h);
                if d == 0.0 {
                    return Vec3::ZERO;
                }
                // Walter et al. 2007, eq. 20, times cos θi
                let value = d * md.g(wo, wi, h) / (4.0 * wo.z);
                fresnel_conductor(wo.dot(h), *eta, *k) * specular_reflectance.eval(uv) * value
            }
            Bsdf::RoughDielectric {
                distribution,
                alpha_u,
                alpha_v,
                eta,
                specular_reflectance,
                specular_transmittance,
                sample_visible,
            } => {
                let md = Microfacet::new(*distribution, *alpha_u, *alpha_v, *sample_visible);
                let Some(g) = RoughInterface::new(wo, wi, *eta) else {
                    return Vec3::ZERO;
                };
                let d = md.eval(g.m);
                let f = fresnel_dielectric(wo.dot(g.m), *eta).0;
                let shadowing = md.g(wo, wi, g.m);
                if g.reflect {
                    // Walter et al. 2007, eq. 20
                    specular_reflectance.eval(uv) * (f * d * shadowing / (4.0 * wo.z.abs()))
                } else {
                    // Walter et al. 2007, eq. 21, with the radiance factor
                    // 1/η² cancelling its η² numerator
                    let (om, im) = (wo.dot(g.m), wi.dot(g.m));
                    let denom = om + g.eta * im;
                    let value = ((1.0 - f) * d * shadowing * om * im / (wo.z * denom * denom)).abs();
                    specular_transmittance.eval(uv) * value
                }
            }
            Bsdf::Plastic { diffuse_reflectance, eta, nonlinear, .. } => {
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return Vec3::ZERO;
                }
                let f_o = fresnel_dielectric(wo.z, *eta).0;
                let f_i = fresnel_dielectric(wi.z, *eta).0;
                let fdr_int = fresnel_diffuse_reflectance(1.0 / eta);
                let diff = plastic_base(diffuse_reflectance.eval(uv), fdr_int, *nonlinear);
                diff * (INV_PI * wi.z * (1.0 - f_o) * (1.0 - f_i) / (eta * eta))
            }
            Bsdf::RoughPlastic {
                distribution,
                alpha,
                diffuse_reflectance,
                specular_reflectance,
                eta,
                nonlinear,
                sample_visible,
                tables,
                ..
            } => {
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return Vec3::ZERO;
                }
                // Specular coat (Walter et al. 2007, eq. 20)
                let md = Microfacet::new(*distribution, *alpha, *alpha, *sample_visible);
                let h = (wo + wi).normalize();
                let d = md.eval(h);
                let f = fresnel_dielectric(wo.dot(h), *eta).0;
                let spec = specular_reflectance.eval(uv) * (f * d * md.g(wo, wi, h) / (4.0 * wo.z));
                // Diffuse base seen through the rough coat (Weidlich & Wilkie 2007)
                let t_o = tables.transmittance(wo.z);
                let t_i = tables.transmittance(wi.z);
                let diff =
                    plastic_base(diffuse_reflectance.eval(uv), tables.internal_reflectance, *nonlinear);
                spec + diff * (INV_PI * wi.z * t_o * t_i / (eta * eta))
            }
            Bsdf::TwoSided { front, back } => {
                if wo.z >= 0.0 {
                    front.eval(wo, wi, uv)
                } else {
                    back.eval(flip(wo), flip(wi), uv)
                }
            }
        }
    }

    /// Solid-angle density of [`Bsdf::sample`] producing `wi` through a
    /// non-delta lobe (0 for pure delta BSDFs).
    pub fn pdf(&self, wo: Vec3, wi: Vec3, uv: Vec2) -> f32 {
        // No density depends on the texture coordinates (yet)
        let _ = uv;
        match self {
            Bsdf::Diffuse { reflectance } => eval_pdf_diffuse(reflectance, wo, wi, uv).1,
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => 0.0,
            Bsdf::RoughConductor { distribution, alpha_u, alpha_v, sample_visible, .. } => {
                let md = Microfacet::new(*distribution, *alpha_u, *alpha_v, *sample_visible);
                pdf_microfacet_reflection(&md, wo, wi)
            }
            Bsdf::RoughDielectric { distribution, alpha_u, alpha_v, eta, sample_visible, .. } => {
                let md = Microfacet::new(*distribution, *alpha_u, *alpha_v, *sample_visible);
                let Some(g) = RoughInterface::new(wo, wi, *eta) else {
                    return 0.0;
                };
                let (om, im) = (wo.dot(g.m), wi.dot(g.m));
                if om * wo.z <= 0.0 || im * wi.z <= 0.0 {
                    return 0.0;
                }
                // Jacobian of the half-vector map (Walter et al. 2007, eqs. 14, 17)
                let dm_dwi = if g.reflect {
                    1.0 / (4.0 * im)
                } else {
                    let denom = om + g.eta * im;
                    g.eta * g.eta * im / (denom * denom)
                };
                let sd = sampling_distribution(md, wo);
                let f = fresnel_dielectric(om, *eta).0;
                let lobe = if g.reflect { f } else { 1.0 - f };
                sd.pdf(wo * wo.z.signum(), g.m) * lobe * dm_dwi.abs()
            }
            Bsdf::Plastic { eta, specular_sampling_weight, .. } => {
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return 0.0;
                }
                let f_o = fresnel_dielectric(wo.z, *eta).0;
                let (_, prob_diffuse) = lobe_probabilities(f_o, *specular_sampling_weight);
                prob_diffuse * wi.z * INV_PI
            }
            Bsdf::RoughPlastic {
                distribution,
                alpha,
                sample_visible,
                specular_sampling_weight,
                tables,
                ..
            } => {
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return 0.0;
                }
                let t_o = tables.transmittance(wo.z);
                let (prob_specular, prob_diffuse) = lobe_probabilities(1.0 - t_o, *specular_sampling_weight);
                let md = Microfacet::new(*distribution, *alpha, *alpha, *sample_visible);
                prob_specular * pdf_microfacet_reflection(&md, wo, wi) + prob_diffuse * wi.z * INV_PI
            }
            Bsdf::TwoSided { front, back } => {
                if wo.z >= 0.0 {
                    front.pdf(wo, wi, uv)
                } else {
                    back.pdf(flip(wo), flip(wi), uv)
                }
            }
        }
    }

    /// [`Bsdf::eval`] and [`Bsdf::pdf`] of the same directions at once,
    /// the diffuse case inline at the caller.
    #[inline]
    pub fn eval_pdf(&self, wo: Vec3, wi: Vec3, uv: Vec2) -> (Vec3, f32) {
        match self {
            Bsdf::Diffuse { reflectance } => eval_pdf_diffuse(reflectance, wo, wi, uv),
            _ => (self.eval(wo, wi, uv), self.pdf(wo, wi, uv)),
        }
    }

    /// Samples wi given wo; `u1` picks a lobe, `u2` the direction. `None`
    /// when the sample carries no energy. The diffuse case is inline at the
    /// caller, the others in [`Bsdf::sample_lobes`].
    #[inline]
    pub fn sample(&self, wo: Vec3, uv: Vec2, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        match self {
            Bsdf::Diffuse { reflectance } => sample_diffuse(reflectance, wo, uv, u2),
            _ => self.sample_lobes(wo, uv, u1, u2),
        }
    }

    /// [`Bsdf::sample`], one arm per material.
    fn sample_lobes(&self, wo: Vec3, uv: Vec2, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        match self {
            Bsdf::Diffuse { reflectance } => sample_diffuse(reflectance, wo, uv, u2),
            Bsdf::Conductor { eta, k, specular_reflectance } => {
                if wo.z <= 0.0 {
                    return None;
                }
                let weight = specular_reflectance.eval(uv) * fresnel_conductor(wo.z, *eta, *k);
                Some(BsdfSample { wi: reflect_z(wo), weight, pdf: 1.0, delta: true })
            }
            Bsdf::RoughConductor {
                distribution,
                alpha_u,
                alpha_v,
                eta,
                k,
                specular_reflectance,
                sample_visible,
            } => {
                if wo.z <= 0.0 {
                    return None;
                }
                let md = Microfacet::new(*distribution, *alpha_u, *alpha_v, *sample_visible);
                let (m, pdf_m) = md.sample(wo, u2);
                let wi = reflect_about(wo, m);
                if pdf_m <= 0.0 || wi.z <= 0.0 {
                    return None;
                }
                let om = wo.dot(m);
                let shadow =
                    if md.sample_visible { md.smith_g1(wi, m) } else { md.g(wo, wi, m) * om / (wo.z * m.z) };
                let weight = fresnel_conductor(om, *eta, *k) * specular_reflectance.eval(uv) * shadow;
                finish(wi, weight, pdf_m / (4.0 * wi.dot(m)), false)
            }
            Bsdf::Dielectric { eta, specular_reflectance, specular_transmittance } => {
                let (r, cos_t, _, eta_ti) = fresnel_dielectric(wo.z, *eta);
                if u1 < r {
                    let weight = specular_reflectance.eval(uv);
                    Some(BsdfSample { wi: reflect_z(wo), weight, pdf: r, delta: true })
                } else {
                    // Snell's law; radiance is compressed by η_ti² on crossing
                    let wi = Vec3::new(-eta_ti * wo.x, -eta_ti * wo.y, cos_t);
                    let weight = specular_transmittance.eval(uv) * (eta_ti * eta_ti);
                    Some(BsdfSample { wi, weight, pdf: 1.0 - r, delta: true })
                }
            }
            Bsdf::ThinDielectric { eta, specular_reflectance, specular_transmittance } => {
                let r = thin_reflectance(wo.z, *eta);
                if u1 < r {
                    Some(BsdfSample {
                        wi: reflect_z(wo),
                        weight: specular_reflectance.eval(uv),
                        pdf: r,
                        delta: true,
                    })
                } else {
                    Some(BsdfSample {
                        wi: -wo,
                        weight: specular_transmittance.eval(uv),
                        pdf: 1.0 - r,
                        delta: true,
                    })
                }
            }
            Bsdf::RoughDielectric {
                distribution,
                alpha_u,
                alpha_v,
                eta,
                specular_reflectance,
                specular_transmittance,
                sample_visible,
            } => {
                if wo.z == 0.0 {
                    return None;
                }
                let md = Microfacet::new(*distribution, *alpha_u, *alpha_v, *sample_visible);
                let sd = sampling_distribution(md, wo);
                let (m, pdf_m) = sd.sample(wo * wo.z.signum(), u2);
                if pdf_m <= 0.0 {
                    return None;
                }
                let om = wo.dot(m);
                let (f, cos_t, eta_it, eta_ti) = fresnel_dielectric(om, *eta);
                let (wi, mut weight, pdf) = if u1 < f {
                    let wi = reflect_about(wo, m);
                    (wi, specular_reflectance.eval(uv), pdf_m * f / (4.0 * wi.dot(m)).abs())
                } else {
                    let wi = refract_about(wo, m, cos_t, eta_ti);
                    let im = wi.dot(m);
                    let denom = om + eta_it * im;
                    let dm_dwi = eta_it * eta_it * im / (denom * denom);
                    let weight = specular_transmittance.eval(uv) * (eta_ti * eta_ti);
                    (wi, weight, pdf_m * (1.0 - f) * dm_dwi.abs())
                };
                weight *= if md.sample_visible {
                    md.smith_g1(wi, m)
                } else {
                    // D G |wo·m| / (|cos θo| pdf_m): exact also when the
                    // sampling roughness is widened
                    md.eval(m) * md.g(wo, wi, m) * om.abs() / (wo.z.abs() * pdf_m)
                };
                finish(wi, weight, pdf, false)
            }
            Bsdf::Plastic {
                diffuse_reflectance,
                specular_reflectance,
                eta,
                nonlinear,
                specular_sampling_weight,
            } => {
                if wo.z <= 0.0 {
                    return None;
                }
                let f_o = fresnel_dielectric(wo.z, *eta).0;
                let (prob_specular, prob_diffuse) = lobe_probabilities(f_o, *specular_sampling_weight);
                if u1 < prob_specular {
                    let weight = specular_reflectance.eval(uv) * (f_o / prob_specular);
                    return Some(BsdfSample { wi: reflect_z(wo), weight, pdf: prob_specular, delta: true });
                }
                let wi = sample_cosine_hemisphere(u2);
                if wi.z <= 0.0 {
                    return None;
                }
                let f_i = fresnel_dielectric(wi.z, *eta).0;
                let fdr_int = fresnel_diffuse_reflectance(1.0 / eta);
                let diff = plastic_base(diffuse_reflectance.eval(uv), fdr_int, *nonlinear);
                let weight = diff * ((1.0 - f_o) * (1.0 - f_i) / (eta * eta * prob_diffuse));
                finish(wi, weight, prob_diffuse * wi.z * INV_PI, false)
            }
            Bsdf::RoughPlastic {
                distribution,
                alpha,
                sample_visible,
                specular_sampling_weight,
                tables,
                ..
            } => {
                if wo.z <= 0.0 {
                    return None;
                }
                let t_o = tables.transmittance(wo.z);
                let (prob_specular, _) = lobe_probabilities(1.0 - t_o, *specular_sampling_weight);
                let wi = if u1 < prob_specular {
                    let md = Microfacet::new(*distribution, *alpha, *alpha, *sample_visible);
                    reflect_about(wo, md.sample(wo, u2).0)
                } else {
                    sample_cosine_hemisphere(u2)
                };
                let pdf = self.pdf(wo, wi, uv);
                if pdf.is_nan() || pdf <= 0.0 {
                    return None;
                }
                finish(wi, self.eval(wo, wi, uv) / pdf, pdf, false)
            }
            Bsdf::TwoSided { front, back } => {
                if wo.z >= 0.0 {
                    front.sample(wo, uv, u1, u2)
                } else {
                    back.sample(flip(wo), uv, u1, u2).map(|s| BsdfSample { wi: flip(s.wi), ..s })
                }
            }
        }
    }

    /// The relative IOR crossed from `wo`'s side to `wi`'s side (Mitsuba's
    /// `BSDFSample3f::eta`): η_it for a transmission through a dielectric,
    /// 1 otherwise. Mitsuba's path integrator scales its Russian-roulette
    /// throughput by the product of these squared.
    #[inline]
    pub fn eta_crossed(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Bsdf::Dielectric { eta, .. } | Bsdf::RoughDielectric { eta, .. } if wo.z * wi.z < 0.0 => {
                if wo.z > 0.0 { *eta } else { 1.0 / eta }
            }
            _ => 1.0,
        }
    }

    /// Every lobe is a Dirac delta: light sampling is pointless.
    #[inline]
    pub fn is_delta(&self) -> bool {
        // The recursion is behind an outlined call, so this inlines at the
        // shading loop (a call there cost ~21 instructions per vertex).
        #[inline(never)]
        fn both_delta(front: &Bsdf, back: &Bsdf) -> bool {
            front.is_delta() && back.is_delta()
        }
        match self {
            Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } => true,
            Bsdf::TwoSided { front, back } => both_delta(front, back),
            _ => false,
        }
    }

    /// Whether any of its values depends on the surface coordinates (a
    /// texture that is not constant): if not, `uv` may be anything.
    pub fn reads_uv(&self) -> bool {
        let textured = |t: &[&Texture]| t.iter().any(|t| !t.is_constant());
        match self {
            Bsdf::Diffuse { reflectance } => textured(&[reflectance]),
            Bsdf::Conductor { specular_reflectance, .. }
            | Bsdf::RoughConductor { specular_reflectance, .. } => textured(&[specular_reflectance]),
            Bsdf::Dielectric { specular_reflectance, specular_transmittance, .. }
            | Bsdf::ThinDielectric { specular_reflectance, specular_transmittance, .. }
            | Bsdf::RoughDielectric { specular_reflectance, specular_transmittance, .. } => {
                textured(&[specular_reflectance, specular_transmittance])
            }
            Bsdf::Plastic { diffuse_reflectance, specular_reflectance, .. }
            | Bsdf::RoughPlastic { diffuse_reflectance, specular_reflectance, .. } => {
                textured(&[diffuse_reflectance, specular_reflectance])
            }
            Bsdf::TwoSided { front, back } => front.reads_uv() || back.reads_uv(),
        }
    }

    /// Transmits light through the surface (two-sided interface).
    pub fn is_transmissive(&self) -> bool {
        matches!(self, Bsdf::Dielectric { .. } | Bsdf::ThinDielectric { .. } | Bsdf::RoughDielectric { .. })
    }

    /// A colour for the albedo AOV.
    pub fn albedo(&self, uv: Vec2) -> Vec3 {
        match self {
            Bsdf::Diffuse { reflectance } => reflectance.eval(uv),
            Bsdf::Plastic { diffuse_reflectance, .. } | Bsdf::RoughPlastic { diffuse_reflectance, .. } => {
                diffuse_reflectance.eval(uv)
            }
            Bsdf::Conductor { specular_reflectance, .. }
            | Bsdf::RoughConductor { specular_reflectance, .. } => specular_reflectance.eval(uv),
            Bsdf::Dielectric { specular_transmittance, .. }
            | Bsdf::ThinDielectric { specular_transmittance, .. }
            | Bsdf::RoughDielectric { specular_transmittance, .. } => specular_transmittance.eval(uv),
            Bsdf::TwoSided { front, .. } => front.albedo(uv),
        }
    }
}

/// Reflectance of a thin slab including its inter-reflections:
/// R' = R + T²R/(1 − R²) = 2R/(1 + R) with T = 1 − R.
fn thin_reflectance(cos_theta: f32, eta: f32) -> f32 {
    let r = fresnel_dielectric(cos_theta.abs(), eta).0;
    2.0 * r / (1.0 + r)
}

/// The plastic's diffuse base including internal scattering: ρ/(1 − F_dr)
/// or, `nonlinear`, ρ/(1 − ρ F_dr) per channel (Mitsuba `plastic` docs).
fn plastic_base(rho: Vec3, fdr: f32, nonlinear: bool) -> Vec3 {
    if nonlinear { rho / (Vec3::ONE - rho * fdr) } else { rho / (1.0 - fdr) }
}

/// (P(specular), P(diffuse)) of a plastic: the specular lobe's energy
/// `spec_energy` weighted by `ssw`, the diffuse by the rest.
fn lobe_probabilities(spec_energy: f32, ssw: f32) -> (f32, f32) {
    let ps = spec_energy * ssw;
    let pd = (1.0 - spec_energy) * (1.0 - ssw);
    let total = ps + pd;
    if total.is_nan() || total <= 0.0 {
        return (0.0, 1.0);
    }
    let ps = ps / total;
    (ps, 1.0 - ps)
}

/// Density of reflecting `wo` about a sampled microfacet normal
/// (Walter et al. 2007, eq. 14), with Mitsuba's visibility checks.
fn pdf_microfacet_reflection(md: &Microfacet, wo: Vec3, wi: Vec3) -> f32 {
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    let h = (wo + wi).normalize();
    if wo.dot(h) <= 0.0 || wi.dot(h) <= 0.0 {
        return 0.0;
    }
    if md.sample_visible {
        md.eval(h) * md.smith_g1(wo, h) / (4.0 * wo.z)
    } else {
        md.pdf(wo, h) / (4.0 * wi.dot(h))
    }
}

/// The distribution a rough dielectric samples from: Walter et al.'s
/// roughness widening (sec. 5.3) unless visible normals are sampled.
fn sampling_distribution(md: Microfacet, wo: Vec3) -> Microfacet {
    if md.sample_visible { md } else { md.scaled(1.2 - 0.2 * wo.z.abs().sqrt()) }
}

/// The generalised half vector of a pair of directions at a dielectric
/// interface (Walter et al. 2007, eq. 16), oriented to +z.
struct RoughInterface {
    m: Vec3,
    reflect: bool,
    /// η_t/η_i as seen from `wo`'s side.
    eta: f32,
}

impl RoughInterface {
    fn new(wo: Vec3, wi: Vec3, eta: f32) -> Option<Self> {
        if wo.z == 0.0 {
            return None;
        }
        let reflect = wo.z * wi.z > 0.0;
        let eta = if wo.z > 0.0 { eta } else { 1.0 / eta };
        let m = wo + wi * if reflect { 1.0 } else { eta };
        let len = m.length();
        if !len.is_finite() || len <= 0.0 {
            return None;
        }
        let m = m / len;
        let m = if m.z < 0.0 { -m } else { m };
        Some(RoughInterface { m, reflect, eta })
    }
}

/// A non-delta sample, or `None` if it carries nothing.
fn finish(wi: Vec3, weight: Vec3, pdf: f32, delta: bool) -> Option<BsdfSample> {
    if !pdf.is_finite() || pdf <= 0.0 || !weight.is_finite() || weight == Vec3::ZERO {
        return None;
    }
    Some(BsdfSample { wi, weight, pdf, delta })
}

#[inline]
fn flip(w: Vec3) -> Vec3 {
    Vec3::new(w.x, w.y, -w.z)
}

/// The polynomial sin/cos stays within 2 ulp of libm over its range.
#[cfg(test)]
#[test]
fn sin_cos_quarter_matches_libm() {
    let ulp = |a: f32, b: f32| (a.to_bits() as i64 - b.to_bits() as i64).abs();
    for i in -100_000..=100_000 {
        let x = std::f32::consts::FRAC_PI_4 * (i as f32 / 100_000.0);
        let (s, c) = sin_cos_quarter(x);
        assert!(ulp(s, x.sin()) <= 2 || (s - x.sin()).abs() < 1e-12, "sin({x}) = {s}, libm {}", x.sin());
        assert!(ulp(c, x.cos()) <= 2, "cos({x}) = {c}, libm {}", x.cos());
    }
}

#[cfg(test)]
#[path = "bsdf_tests.rs"]
mod tests;
