//! Eight-lane shading for [`super::wavefront`] (stub).

use super::path::PathIntegrator;
use super::wavefront::Lane;
use super::Counters;
use crate::sampling::BounceSample;
use crate::scene::light::LightContext;
use crate::scene::{Intersection, Scene};

/// The eight-wide kernel and its pending lanes.
pub(crate) struct Kernel {}

impl Kernel {
    pub(crate) fn new(_it: &PathIntegrator) -> Option<Kernel> {
        None
    }
    pub(crate) fn begin(&mut self) {}
    pub(crate) fn admit(
        &mut self,
        _scene: &Scene,
        _lights: &LightContext,
        _i: u32,
        _its: &Intersection,
        _lane: &Lane,
        _u: BounceSample,
    ) -> bool {
        false
    }
    pub(crate) fn run(
        &mut self,
        _scene: &Scene,
        _it: &PathIntegrator,
        _lanes: &mut [Lane],
        _next: &mut Vec<u32>,
        _counters: &mut Counters,
    ) {
    }
}
