//! The table reads of packet shading behind a trait, so that a frame's reads can be recorded
//! and replayed alone: the `roofline` path of `skyscatter bench`, which does for every pixel
//! the same table taps and blends at the same coordinates as the real frame and nothing else
//! (no ray math, no mappings, no tone mapping), measures how close a frame is to the cost of
//! its irreducible work.

use super::shade::Scene;
use crate::mapping::TableSizes;
use crate::simd::gather::{bilinear_lanes_x8, sample_slab_x8, sample_slice_x8};
use crate::simd::mapping::ScatteringCoordX8;
use crate::simd::transmittance_uv_x8;
use crate::simd::{RadiusX8, ShellX8};
use crate::tables::lanes::{CameraSlice, LaneTable2, ScatteringSlab};
use rayon::prelude::*;
use wide::f32x8;

/// Which cut of the scattering tables a lookup reads (see [`crate::tables::lanes`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cut {
    /// The camera's (mu, nu) slice.
    Camera,
    /// The slab at the ground.
    Ground,
    /// The slab at the top of the atmosphere.
    Top,
}

/// The tables of one frame in the renderer's layout: the scattering cuts and the 2D tables.
#[derive(Clone, Copy)]
pub struct Cuts<'a> {
    /// `None` for a camera above the atmosphere (its rays start at the top).
    pub camera: Option<&'a CameraSlice>,
    pub ground: &'a ScatteringSlab,
    pub top: &'a ScatteringSlab,
    pub transmittance: &'a LaneTable2,
    pub irradiance: &'a LaneTable2,
}

impl<'a> Cuts<'a> {
    /// The cuts of `scene` with the camera slice `camera`.
    pub fn new(scene: &'a Scene, camera: Option<&'a CameraSlice>) -> Cuts<'a> {
        let slabs = scene.slabs();
        Cuts {
            camera,
            ground: &slabs.ground,
            top: &slabs.top,
            transmittance: &slabs.transmittance,
            irradiance: &slabs.irradiance,
        }
    }
}

/// Where packet shading gets its table values from.
pub trait TableReads {
    /// Combined scattering and single Mie scattering at `coord` in `cut` (phase not applied;
    /// the camera slice ignores `u_r` and `u_mu_s`, the slabs `u_r`).
    fn scattering(
        &mut self,
        cuts: &Cuts,
        cut: Cut,
        coord: &ScatteringCoordX8,
    ) -> ([f32x8; 3], [f32x8; 3]);
    /// Transmittance-table value at texture coordinates (u, v).
    fn transmittance(&mut self, cuts: &Cuts, u: f32x8, v: f32x8) -> [f32x8; 3];
    /// Irradiance-table value at texture coordinates (u, v).
    fn irradiance(&mut self, cuts: &Cuts, u: f32x8, v: f32x8) -> [f32x8; 3];

    /// T(r, mu) to the top: the transmittance mapping, then [`Self::transmittance`].
    #[inline(always)]
    fn transmittance_to_top(
        &mut self,
        shell: &ShellX8,
        sizes: &TableSizes,
        cuts: &Cuts,
        r: impl Into<RadiusX8>,
        mu: f32x8,
    ) -> [f32x8; 3] {
        let (u, v) = transmittance_uv_x8(shell, sizes, r, mu);
        self.transmittance(cuts, u, v)
    }
}

/// Reads the tables (the real-time path).
#[derive(Clone, Copy, Debug, Default)]
pub struct DirectReads;

impl TableReads for DirectReads {
    #[inline(always)]
    fn scattering(
        &mut self,
        cuts: &Cuts,
        cut: Cut,
        coord: &ScatteringCoordX8,
    ) -> ([f32x8; 3], [f32x8; 3]) {
        match (cut, cuts.camera) {
            (Cut::Camera, Some(slice)) => sample_slice_x8(slice, coord),
            (Cut::Ground, _) => sample_slab_x8(cuts.ground, coord),
            // The camera's rays start at the top when it has no slice.
            (Cut::Top, _) | (Cut::Camera, None) => sample_slab_x8(cuts.top, coord),
        }
    }
    #[inline(always)]
    fn transmittance(&mut self, cuts: &Cuts, u: f32x8, v: f32x8) -> [f32x8; 3] {
        bilinear_lanes_x8(cuts.transmittance, u, v)
    }
    #[inline(always)]
    fn irradiance(&mut self, cuts: &Cuts, u: f32x8, v: f32x8) -> [f32x8; 3] {
        bilinear_lanes_x8(cuts.irradiance, u, v)
    }
}

/// One table read of a packet, with its coordinates.
#[derive(Clone, Copy, Debug)]
pub enum Read {
    Scattering(Cut, ScatteringCoordX8),
    Transmittance(f32x8, f32x8),
    Irradiance(f32x8, f32x8),
}

/// Reads the tables and records every read in order.
#[derive(Clone, Debug, Default)]
pub struct RecordedReads {
    pub reads: Vec<Read>,
}

impl TableReads for RecordedReads {
    fn scattering(
        &mut self,
        cuts: &Cuts,
        cut: Cut,
        coord: &ScatteringCoordX8,
    ) -> ([f32x8; 3], [f32x8; 3]) {
        self.reads.push(Read::Scattering(cut, *coord));
        DirectReads.scattering(cuts, cut, coord)
    }
    fn transmittance(&mut self, cuts: &Cuts, u: f32x8, v: f32x8) -> [f32x8; 3] {
        self.reads.push(Read::Transmittance(u, v));
        DirectReads.transmittance(cuts, u, v)
    }
    fn irradiance(&mut self, cuts: &Cuts, u: f32x8, v: f32x8) -> [f32x8; 3] {
        self.reads.push(Read::Irradiance(u, v));
        DirectReads.irradiance(cuts, u, v)
    }
}

/// Replays recorded reads (one list per band of the frame, bands shared by rayon as in the
/// frame) on `scene`'s tables with the frame's camera slice, and returns the sum of every
/// value read, so that none of the work can be optimised away.
pub fn replay(scene: &Scene, camera: Option<&CameraSlice>, bands: &[RecordedReads]) -> f32 {
    let cuts = Cuts::new(scene, camera);
    bands
        .par_iter()
        .map(|band| {
            let mut sum = f32x8::ZERO;
            let mut reads = DirectReads;
            for read in &band.reads {
                let values = match read {
                    Read::Scattering(cut, coord) => {
                        let (s, m) = reads.scattering(&cuts, *cut, coord);
                        [s[0] + m[0], s[1] + m[1], s[2] + m[2]]
                    }
                    Read::Transmittance(u, v) => reads.transmittance(&cuts, *u, *v),
                    Read::Irradiance(u, v) => reads.irradiance(&cuts, *u, *v),
                };
                sum += values[0] + values[1] + values[2];
            }
            sum.reduce_add()
        })
        .sum()
}
