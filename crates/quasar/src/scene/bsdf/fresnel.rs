//! Fresnel equations for dielectrics and conductors.

/// Unpolarized Fresnel reflectance of a dielectric interface with relative
/// index `eta` (interior over exterior) for incident cosine `cos_i`
/// (positive: from outside). Returns `(R, cos_t, eta_it, eta_ti)`: the
/// signed cosine of the refracted direction (opposite in sign to `cos_i`,
/// 0 at total internal reflection) and the relative indices incident over
/// transmitted and back, as Mitsuba 3's `fresnel`.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> (f32, f32, f32, f32) {
    let outside = cos_i >= 0.0;
    let (eta_it, eta_ti) = if outside {
        (eta, 1.0 / eta)
    } else {
        (1.0 / eta, eta)
    };
    let cos_t2 = 1.0 - eta_ti * eta_ti * (1.0 - cos_i * cos_i);
    let ci = cos_i.abs();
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
    let cos_t = if outside { -ct } else { ct };
    (r.clamp(0.0, 1.0), cos_t, eta_it, eta_ti)
}

/// Unpolarized Fresnel reflectance of a conductor with complex relative
/// index `eta + i k`, for the cosine `cos_i` in [0, 1] (the exact
/// expression, e.g. pbrt-v4 §9.5 / Mitsuba 3's `fresnel_conductor`).
#[inline]
pub fn fresnel_conductor(cos_i: f32, eta: f32, k: f32) -> f32 {
    let c = cos_i.clamp(0.0, 1.0) as f64;
    let (eta, k) = (eta as f64, k as f64);
    let c2 = c * c;
    let s2 = 1.0 - c2;
    let eta2 = eta * eta;
    let k2 = k * k;
    let t0 = eta2 - k2 - s2;
    let a2b2 = (t0 * t0 + 4.0 * eta2 * k2).sqrt();
    let a = (0.5 * (a2b2 + t0)).max(0.0).sqrt();
    let t1 = a2b2 + c2;
    let t2 = 2.0 * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = c2 * a2b2 + s2 * s2;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    (0.5 * (rp + rs)) as f32
}

/// [`fresnel_conductor`] per RGB channel.
#[inline]
pub fn fresnel_conductor_rgb(cos_i: f32, eta: glam::Vec3, k: glam::Vec3) -> glam::Vec3 {
    glam::Vec3::new(
        fresnel_conductor(cos_i, eta.x, k.x),
        fresnel_conductor(cos_i, eta.y, k.y),
        fresnel_conductor(cos_i, eta.z, k.z),
    )
}

/// Hemispherical average of the dielectric Fresnel reflectance under
/// uniform (cosine-weighted) illumination, for relative index `eta`: the
/// polynomial fits Mitsuba 3 uses — Egan & Hilgeman 1973 for `eta` < 1,
/// d'Eon & Irving 2011 (in 1/eta) otherwise.
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    if eta < 1.0 {
        0.0636 / eta + eta * (eta * -1.4399 + 0.7099) + 0.6681
    } else {
        let x = 1.0 / eta;
        [0.919317f32, -3.4793, 6.75335, -7.80989, 4.98554, -1.36881]
            .iter()
            .rev()
            .fold(0.0, |acc, &c| acc * x + c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dielectric_normal_incidence_and_tir() {
        let eta = 1.5f32;
        let (r, cos_t, _, _) = fresnel_dielectric(1.0, eta);
        let r0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
        assert!((r - r0).abs() < 1e-6 && (cos_t + 1.0).abs() < 1e-6);
        // From inside beyond the critical angle: total internal reflection.
        let (r, cos_t, _, _) = fresnel_dielectric(-0.1, eta);
        assert_eq!((r, cos_t), (1.0, 0.0));
        // Reciprocity: same reflectance from both sides for matching angles.
        let ci: f32 = 0.7;
        let (r1, ct, _, _) = fresnel_dielectric(ci, eta);
        let (r2, _, _, _) = fresnel_dielectric(ct, eta);
        assert!((r1 - r2).abs() < 1e-5);
    }

    /// The fits against 2 ∫ R(μ) μ dμ by the midpoint rule.
    #[test]
    fn diffuse_reflectance_fits() {
        for eta in [0.6f32, 0.8, 1.2, 1.5, 2.0] {
            let n = 20000;
            let avg: f64 = (0..n)
                .map(|i| {
                    let mu = (i as f64 + 0.5) / n as f64;
                    2.0 * mu * fresnel_dielectric(mu as f32, eta).0 as f64 / n as f64
                })
                .sum();
            let fit = fresnel_diffuse_reflectance(eta) as f64;
            assert!(
                (fit - avg).abs() < 0.01 * avg.max(0.05),
                "{eta}: fit {fit}, exact {avg}"
            );
        }
    }

    #[test]
    fn conductor_limits() {
        // eta = 0, k = 1 is Mitsuba's "none" material: a perfect mirror.
        for c in [0.1, 0.5, 1.0] {
            assert!((fresnel_conductor(c, 0.0, 1.0) - 1.0).abs() < 1e-6);
        }
        // k = 0 reduces to the dielectric formula.
        let (r, ..) = fresnel_dielectric(0.6, 1.5);
        assert!((fresnel_conductor(0.6, 1.5, 0.0) - r).abs() < 1e-5);
    }
}
