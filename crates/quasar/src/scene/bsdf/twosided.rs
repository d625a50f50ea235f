//! `twosided`: makes a one-sided BSDF reflect on both sides (one nested
//! BSDF) or gives each side its own (two nested BSDFs, front first).

use super::{Bsdf, BsdfContext, BsdfSample};
use glam::{Vec2, Vec3};
use std::sync::Arc;

/// Front and back BSDFs; the back one sees directions mirrored in z.
#[derive(Clone, Debug)]
pub struct TwoSided {
    /// Used when `wi` is on the +z side.
    pub front: Arc<dyn Bsdf>,
    /// Used, mirrored, when `wi` is on the -z side.
    pub back: Arc<dyn Bsdf>,
}

#[inline]
fn flip(w: Vec3) -> Vec3 {
    Vec3::new(w.x, w.y, -w.z)
}

impl Bsdf for TwoSided {
    fn reflects_only(&self) -> bool {
        self.front.reflects_only() && self.back.reflects_only()
    }

    fn reads_uv(&self) -> bool {
        self.front.reads_uv() || self.back.reads_uv()
    }

    fn eval(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> Vec3 {
        if wi.z > 0.0 {
            self.front.eval(ctx, wi, wo)
        } else {
            self.back.eval(ctx, flip(wi), flip(wo))
        }
    }

    fn pdf(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> f32 {
        if wi.z > 0.0 {
            self.front.pdf(ctx, wi, wo)
        } else {
            self.back.pdf(ctx, flip(wi), flip(wo))
        }
    }

    fn eval_pdf(&self, ctx: &BsdfContext, wi: Vec3, wo: Vec3) -> (Vec3, f32) {
        if wi.z > 0.0 {
            self.front.eval_pdf(ctx, wi, wo)
        } else {
            self.back.eval_pdf(ctx, flip(wi), flip(wo))
        }
    }

    fn sample(&self, ctx: &BsdfContext, wi: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        if wi.z > 0.0 {
            self.front.sample(ctx, wi, u_lobe, u)
        } else {
            let mut s = self.back.sample(ctx, flip(wi), u_lobe, u)?;
            s.wo = flip(s.wo);
            Some(s)
        }
    }

    fn is_delta(&self) -> bool {
        self.front.is_delta() && self.back.is_delta()
    }

    fn albedo(&self, ctx: &BsdfContext) -> Vec3 {
        self.front.albedo(ctx)
    }

    fn is_diffuse(&self) -> bool {
        self.front.is_diffuse() && self.back.is_diffuse()
    }

    fn as_two_sided(&self) -> Option<&TwoSided> {
        Some(self)
    }
}
