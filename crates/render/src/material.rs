//! Materials: how a surface scatters light (pbrt-v4's BSDF, reduced to four models).
//!
//! Every function works in world space with `n` the unit shading normal turned towards the
//! outgoing direction `wo` (both unit, pointing away from the surface), except [`Material::Glass`],
//! which needs to know the side: it gets the outward normal and works out the rest itself.
//! Colours are linear RGB in `DVec3`.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};

use crate::sampler::{cosine_hemisphere, to_world};

/// Linear RGB.
pub type Color = DVec3;

/// Roughness below this is treated as a perfect mirror: the Blinn–Phong exponent 2/r⁴ − 2
/// exceeds 10⁸ there, a lobe narrower than a pixel of any sane image.
const MIRROR_ROUGHNESS: f64 = 1e-2;

/// A surface's scattering model.
#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    /// Lambertian: f = albedo/π.
    Diffuse {
        /// Reflectance in [0, 1] per channel.
        albedo: Color,
    },
    /// A diffuse base under a clear dielectric coat (porcelain, plastic): Schlick's Fresnel
    /// F(θ) with F₀ from `ior` splits the energy between a Blinn–Phong microfacet
    /// reflection (exponent 2/roughness⁴ − 2) and the diffuse base.
    Glossy {
        /// Reflectance of the diffuse base.
        albedo: Color,
        /// Microfacet roughness in [0, 1].
        roughness: f64,
        /// Index of refraction of the coat.
        ior: f64,
    },
    /// A conductor: Schlick's Fresnel with F₀ = `color`, Blinn–Phong lobe; a perfect mirror
    /// for roughness 0.
    Metal {
        /// Reflectance at normal incidence, F₀.
        color: Color,
        /// Microfacet roughness in [0, 1]; 0 is a mirror.
        roughness: f64,
    },
    /// A smooth dielectric: exact Fresnel reflectance, refraction by Snell's law, `tint`
    /// multiplying transmitted light.
    Glass {
        /// Transmittance per channel.
        tint: Color,
        /// Index of refraction.
        ior: f64,
    },
}

impl Default for Material {
    fn default() -> Self {
        Material::Diffuse {
            albedo: Color::splat(0.7),
        }
    }
}

/// A direction chosen by [`Material::sample`] and its weight f·|cos θ|/pdf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// The sampled incident direction, in world space.
    pub wi: DVec3,
    /// f·|cos θ|/pdf for that direction.
    pub weight: Color,
    /// A delta lobe (mirror, glass): light sampling cannot reach it.
    pub specular: bool,
    /// The ray passes through the surface (it must be spawned on the other side).
    pub transmitted: bool,
}

/// Schlick's approximation of Fresnel reflectance, F₀ + (1 − F₀)(1 − cos θ)⁵.
fn schlick(f0: Color, cos_theta: f64) -> Color {
    let m = (1.0 - cos_theta).clamp(0.0, 1.0);
    let m5 = m * m * m * m * m;
    f0 + (Color::ONE - f0) * m5
}

/// Unpolarised Fresnel reflectance of a smooth dielectric interface for light arriving at
/// cos θᵢ from the side with index 1 into index `eta` (pbrt-v4 `FrDielectric`); 1 under total
/// internal reflection.
pub fn fresnel_dielectric(cos_theta_i: f64, eta: f64) -> f64 {
    let (cos_i, eta) = if cos_theta_i < 0.0 {
        (-cos_theta_i, 1.0 / eta)
    } else {
        (cos_theta_i, eta)
    };
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_parl * r_parl + r_perp * r_perp)
}

fn reflect(wo: DVec3, n: DVec3) -> DVec3 {
    -wo + 2.0 * wo.dot(n) * n
}

/// Blinn–Phong exponent for a roughness in (0, 1]: e = 2/α² − 2 with α = roughness², the
/// usual mapping between Beckmann-like α and Phong exponents (Walter et al., EGSR 2007).
fn phong_exponent(roughness: f64) -> f64 {
    let alpha = (roughness * roughness).max(1e-6);
    2.0 / (alpha * alpha) - 2.0
}

/// Normalised Blinn–Phong distribution D(h) = (e + 2)/(2π) · cosᵉθₕ, ∫ D cos θₕ dω = 1.
fn blinn_phong_d(e: f64, cos_h: f64) -> f64 {
    if cos_h <= 0.0 {
        0.0
    } else {
        (e + 2.0) / (2.0 * PI) * cos_h.powf(e)
    }
}

/// Samples a half vector around `n` with density D(h) cos θₕ.
fn sample_blinn_phong(e: f64, n: DVec3, u: DVec2) -> DVec3 {
    let cos_h = u.x.powf(1.0 / (e + 2.0));
    let sin_h = (1.0 - cos_h * cos_h).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    to_world(DVec3::new(sin_h * phi.cos(), sin_h * phi.sin(), cos_h), n)
}

/// The Blinn–Phong lobe of exponent `e` around `n` for one pair of directions: the half
/// vector h, cos θₕ and D(h).
struct Lobe {
    h: DVec3,
    cos_h: f64,
    d: f64,
}

impl Lobe {
    fn new(e: f64, wo: DVec3, wi: DVec3, n: DVec3) -> Self {
        let h = (wo + wi).normalize();
        let cos_h = h.dot(n);
        Self {
            h,
            cos_h,
            d: blinn_phong_d(e, cos_h),
        }
    }

    /// The microfacet reflection f·cos θᵢ with Fresnel factor `fresnel`, with the bounded
    /// denominator 4·max(cos θᵢ, cos θₒ) (Kelemen and Szirmay-Kalos, Eurographics 2001) in
    /// place of a shadowing term (cos θₒ, cos θᵢ > 0).
    fn reflection(&self, fresnel: Color, cos_o: f64, cos_i: f64) -> Color {
        fresnel * (self.d * cos_i / (4.0 * cos_o.max(cos_i)))
    }

    /// The density of wi when h is sampled with density D(h) cos θₕ: D cos θₕ / (4 wo·h).
    fn pdf(&self, wo: DVec3) -> f64 {
        self.d * self.cos_h / (4.0 * wo.dot(self.h)).max(f64::MIN_POSITIVE)
    }
}

impl Material {
    /// The material with every glossy lobe at least `min_roughness` rough: path
    /// regularisation (Kaplanyan and Dachsbacher, EGSR 2013). Applied after a diffuse
    /// bounce, it turns the caustic paths diffuse → glossy → light, which only a lucky
    /// BSDF sample finds, into smooth ones that light sampling handles; it biases those
    /// paths slightly towards blur and removes the fireflies they cause.
    pub fn regularized(&self, min_roughness: f64) -> Material {
        match *self {
            Material::Glossy {
                albedo,
                roughness,
                ior,
            } => Material::Glossy {
                albedo,
                roughness: roughness.max(min_roughness),
                ior,
            },
            Material::Metal { color, roughness } => Material::Metal {
                color,
                roughness: roughness.max(min_roughness),
            },
            ref other => other.clone(),
        }
    }

    /// Whether the material has any non-delta lobe, so that light sampling is worthwhile.
    pub fn has_smooth_lobe(&self) -> bool {
        match self {
            Material::Diffuse { .. } | Material::Glossy { .. } => true,
            Material::Metal { roughness, .. } => *roughness >= MIRROR_ROUGHNESS,
            Material::Glass { .. } => false,
        }
    }

    /// f(wo, wi)·cos θᵢ for light sampling (zero for delta lobes).
    pub fn eval(&self, wo: DVec3, wi: DVec3, n: DVec3) -> Color {
        self.eval_and_pdf(wo, wi, n).0
    }

    /// The density (solid angle) with which [`Material::sample`] picks `wi`, for multiple
    /// importance sampling; 0 for delta lobes.
    pub fn pdf(&self, wo: DVec3, wi: DVec3, n: DVec3) -> f64 {
        self.eval_and_pdf(wo, wi, n).1
    }

    /// [`Material::eval`] and [`Material::pdf`] together: light sampling needs both for the
    /// same pair of directions, and they share the half vector and the Blinn–Phong
    /// distribution D(h), whose `powf` is the costliest step of shading.
    pub fn eval_and_pdf(&self, wo: DVec3, wi: DVec3, n: DVec3) -> (Color, f64) {
        let (cos_o, cos_i) = (wo.dot(n), wi.dot(n));
        if cos_i <= 0.0 || cos_o <= 0.0 {
            return (Color::ZERO, 0.0);
        }
        match *self {
            Material::Diffuse { albedo } => (albedo * (cos_i / PI), cos_i / PI),
            Material::Glossy {
                albedo,
                roughness,
                ior,
            } => {
                let f = schlick(Color::splat(dielectric_f0(ior)), cos_o).x;
                let coat = Lobe::new(phong_exponent(roughness.max(MIRROR_ROUGHNESS)), wo, wi, n);
                let value = albedo * ((1.0 - f) * cos_i / PI)
                    + coat.reflection(Color::splat(f), cos_o, cos_i);
                // A mirror coat is a delta lobe: sampling picks wi there with density 0.
                let spec = if roughness < MIRROR_ROUGHNESS {
                    0.0
                } else {
                    coat.pdf(wo)
                };
                (value, (1.0 - f) * cos_i / PI + f * spec)
            }
            Material::Metal { color, roughness } if roughness >= MIRROR_ROUGHNESS => {
                let lobe = Lobe::new(phong_exponent(roughness), wo, wi, n);
                let f = schlick(color, wo.dot(lobe.h));
                (lobe.reflection(f, cos_o, cos_i), lobe.pdf(wo))
            }
            Material::Metal { .. } | Material::Glass { .. } => (Color::ZERO, 0.0),
        }
    }

    /// Chooses an incident direction for the outgoing `wo` with two random numbers and a
    /// third for choosing a lobe. `n` is the shading normal facing `wo`, except for glass,
    /// where it is the outward normal and `wo` may be on either side.
    pub fn sample(&self, wo: DVec3, n: DVec3, u: DVec2, u_lobe: f64) -> Option<BsdfSample> {
        match *self {
            Material::Diffuse { albedo } => Some(sample_diffuse(albedo, n, u)),
            Material::Glossy {
                albedo,
                roughness,
                ior,
            } => sample_glossy(albedo, roughness, ior, wo, n, u, u_lobe),
            Material::Metal { color, roughness } => sample_metal(color, roughness, wo, n, u),
            Material::Glass { tint, ior } => Some(sample_glass(tint, ior, wo, n, u_lobe)),
        }
    }
}

/// [`Material::sample`] of a Lambertian surface: a cosine-distributed direction, weight ρ.
fn sample_diffuse(albedo: Color, n: DVec3, u: DVec2) -> BsdfSample {
    BsdfSample {
        wi: to_world(cosine_hemisphere(u), n),
        weight: albedo,
        specular: false,
        transmitted: false,
    }
}

/// [`Material::sample`] of [`Material::Glossy`]: the coat with probability F, else the
/// diffuse base.
fn sample_glossy(
    albedo: Color,
    roughness: f64,
    ior: f64,
    wo: DVec3,
    n: DVec3,
    u: DVec2,
    u_lobe: f64,
) -> Option<BsdfSample> {
    let f = schlick(Color::splat(dielectric_f0(ior)), wo.dot(n)).x;
    if u_lobe >= f {
        // Diffuse lobe, chosen with probability 1 − F: weight (1 − F)ρ/(1 − F).
        return Some(sample_diffuse(albedo, n, u));
    }
    if roughness < MIRROR_ROUGHNESS {
        return Some(BsdfSample {
            wi: reflect(wo, n),
            weight: Color::ONE,
            specular: true,
            transmitted: false,
        });
    }
    // Coat lobe with probability F: weight F·D/(4 max cos)·cos θᵢ / (F·pdf).
    let e = phong_exponent(roughness);
    let (wi, w) = sample_microfacet(e, wo, n, u)?;
    Some(BsdfSample {
        wi,
        weight: Color::splat(w),
        specular: false,
        transmitted: false,
    })
}

/// [`Material::sample`] of [`Material::Metal`]: the mirror direction, or a Blinn–Phong
/// lobe around it.
fn sample_metal(color: Color, roughness: f64, wo: DVec3, n: DVec3, u: DVec2) -> Option<BsdfSample> {
    if roughness < MIRROR_ROUGHNESS {
        return Some(BsdfSample {
            wi: reflect(wo, n),
            weight: schlick(color, wo.dot(n)),
            specular: true,
            transmitted: false,
        });
    }
    let (wi, w) = sample_microfacet(phong_exponent(roughness), wo, n, u)?;
    let h = (wo + wi).normalize();
    Some(BsdfSample {
        wi,
        weight: schlick(color, wo.dot(h)) * w,
        specular: false,
        transmitted: false,
    })
}

/// [`Material::sample`] of [`Material::Glass`]: reflection with the Fresnel probability,
/// else refraction by Snell's law; `n` is the outward normal.
fn sample_glass(tint: Color, ior: f64, wo: DVec3, n: DVec3, u_lobe: f64) -> BsdfSample {
    let cos_o = wo.dot(n);
    let f = fresnel_dielectric(cos_o, ior);
    if u_lobe < f {
        // Reflection about the normal on wo's side.
        let side = if cos_o >= 0.0 { n } else { -n };
        return BsdfSample {
            wi: reflect(wo, side),
            weight: Color::ONE,
            specular: true,
            transmitted: false,
        };
    }
    let (side, eta) = if cos_o >= 0.0 {
        (n, ior)
    } else {
        (-n, 1.0 / ior)
    };
    let cos_i = wo.dot(side);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let wi = (-wo / eta + (cos_i / eta - cos_t) * side).normalize();
    // Radiance is not scaled by 1/η² here: we trace importance from the camera
    // and every path both enters and leaves, so the factors cancel.
    BsdfSample {
        wi,
        weight: tint,
        specular: true,
        transmitted: true,
    }
}

/// Reflectance at normal incidence of a dielectric of index `ior` in air: ((η−1)/(η+1))².
fn dielectric_f0(ior: f64) -> f64 {
    let r = (ior - 1.0) / (ior + 1.0);
    r * r
}

/// Samples wi by a Blinn–Phong half vector and returns it with the weight of the bounded
/// microfacet lobe without its Fresnel factor:
/// [D/(4 max(cos θᵢ, cos θₒ)) cos θᵢ] / [D cos θₕ/(4 wo·h)] = (wo·h) cos θᵢ / (cos θₕ max(cos θᵢ, cos θₒ)).
fn sample_microfacet(e: f64, wo: DVec3, n: DVec3, u: DVec2) -> Option<(DVec3, f64)> {
    let h = sample_blinn_phong(e, n, u);
    let wo_h = wo.dot(h);
    if wo_h <= 0.0 {
        return None;
    }
    let wi = reflect(wo, h);
    let (cos_i, cos_o, cos_h) = (wi.dot(n), wo.dot(n), h.dot(n));
    if cos_i <= 0.0 || cos_h <= 0.0 {
        return None;
    }
    Some((wi, (wo_h * cos_i / (cos_h * cos_i.max(cos_o))).min(1.0)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;

    #[test]
    fn fresnel_of_glass_at_normal_incidence() {
        // ((1.5 − 1)/(1.5 + 1))² = 0.04 from both sides.
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-12);
        assert!((fresnel_dielectric(-1.0, 1.5) - 0.04).abs() < 1e-12);
        // Total internal reflection beyond the critical angle asin(1/1.5) ≈ 41.8°.
        assert_eq!(fresnel_dielectric(-(50f64.to_radians().cos()), 1.5), 1.0);
    }

    #[test]
    fn refraction_obeys_snell() {
        let glass = Material::Glass {
            tint: Color::ONE,
            ior: 1.5,
        };
        let n = DVec3::Z;
        let wo = DVec3::new(30f64.to_radians().sin(), 0.0, 30f64.to_radians().cos());
        let s = glass.sample(wo, n, DVec2::ZERO, 0.999).unwrap();
        assert!(s.transmitted);
        let sin_t = (s.wi.x * s.wi.x + s.wi.y * s.wi.y).sqrt();
        assert!((sin_t * 1.5 - 0.5).abs() < 1e-12, "{sin_t}");
        assert!(s.wi.z < 0.0 && s.wi.x < 0.0);
    }

    /// Monte Carlo estimate of the directional albedo ∫ f cos θᵢ dωᵢ two ways: by the
    /// sampling weights, and by eval with uniform hemisphere sampling. They must agree, and
    /// stay ≤ 1 (energy conservation).
    #[test]
    fn sampling_weights_agree_with_eval() {
        let n = DVec3::Z;
        for material in [
            Material::Diffuse {
                albedo: Color::splat(0.8),
            },
            Material::Glossy {
                albedo: Color::splat(0.8),
                roughness: 0.3,
                ior: 1.5,
            },
            Material::Metal {
                color: Color::splat(0.9),
                roughness: 0.4,
            },
        ] {
            for theta in [0.1f64, 0.7, 1.2] {
                let wo = DVec3::new(theta.sin(), 0.0, theta.cos());
                let count = 200_000;
                let mut by_weight = 0.0;
                let mut by_eval = 0.0;
                let mut s = Sampler::new(0, 0, 0, 7);
                for _ in 0..count {
                    if let Some(b) = material.sample(wo, n, s.next_2d(), s.next_1d()) {
                        by_weight += b.weight.x;
                    }
                    // Uniform hemisphere: pdf 1/(2π).
                    let u = s.next_2d();
                    let z = u.x;
                    let r = (1.0 - z * z).sqrt();
                    let wi = DVec3::new(r * (2.0 * PI * u.y).cos(), r * (2.0 * PI * u.y).sin(), z);
                    by_eval += material.eval(wo, wi, n).x * 2.0 * PI;
                }
                by_weight /= count as f64;
                by_eval /= count as f64;
                assert!(by_weight <= 1.0 + 1e-9, "{material:?} {by_weight}");
                // The weight is clamped at 1 for rare grazing samples, and uniform sampling
                // of a narrow lobe is noisy: agree to 3 %.
                assert!(
                    (by_weight - by_eval).abs() < 0.03,
                    "{material:?} θ={theta}: {by_weight} vs {by_eval}"
                );
            }
        }
    }
}
