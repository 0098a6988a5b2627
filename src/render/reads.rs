//! The table reads of packet shading behind a trait, so that a frame's reads can be recorded
//! and replayed alone: the `roofline` path of `skyscatter bench`, which does for every pixel
//! the same table taps and blends at the same coordinates as the real frame and nothing else
//! (no ray math, no mappings, no tone mapping), measures how close a frame is to the cost of
//! its irreducible work.

use super::shade::Scene;
use crate::simd::lanes::{CameraSlice, LaneRow, ScatteringSlab, TransmittanceRow};
use crate::simd::mapping::CutCoordX8;
use crate::simd::Vec3x8;
use wide::f32x8;

/// Which cut of the scattering tables a lookup reads (see [`crate::simd::lanes`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cut {
    /// The camera's (mu, nu) slice.
    Camera,
    /// The slab at the ground.
    Ground,
    /// The slab at the top of the atmosphere.
    Top,
}

/// Which row of the transmittance table a lookup reads: every transmittance of a frame is
/// at the radius where the rays start (the camera, or the top for a camera above it) or at the
/// ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Row {
    Start,
    Ground,
}

/// The tables of one frame in the renderer's layout: the scattering cuts and the rows of the
/// 2D tables.
#[derive(Clone, Copy)]
pub struct Cuts<'a> {
    /// `None` for a camera above the atmosphere (its rays start at the top).
    pub camera: Option<&'a CameraSlice>,
    pub ground: &'a ScatteringSlab,
    /// See [`super::shade::Slabs::ground_rays_scatter`].
    pub ground_rays_scatter: bool,
    pub top: &'a ScatteringSlab,
    /// Transmittance at the rays' start radius and at the ground, irradiance at the ground.
    pub transmittance_start: &'a TransmittanceRow,
    pub transmittance_ground: &'a TransmittanceRow,
    pub irradiance_ground: &'a LaneRow,
}

impl<'a> Cuts<'a> {
    /// The cuts of `scene` with the camera's slice and transmittance row.
    pub fn new(
        scene: &'a Scene,
        camera: Option<&'a CameraSlice>,
        transmittance_start: &'a TransmittanceRow,
    ) -> Cuts<'a> {
        let slabs = scene.slabs();
        Cuts {
            camera,
            ground: &slabs.ground,
            ground_rays_scatter: slabs.ground_rays_scatter,
            top: &slabs.top,
            transmittance_start,
            transmittance_ground: &slabs.transmittance_ground,
            irradiance_ground: &slabs.irradiance_ground,
        }
    }

    /// The transmittance row `row`.
    #[inline(always)]
    pub fn transmittance_row(&self, row: Row) -> &'a TransmittanceRow {
        match row {
            Row::Start => self.transmittance_start,
            Row::Ground => self.transmittance_ground,
        }
    }
}

/// Where packet shading gets its table values from.
pub trait TableReads {
    /// Combined scattering and single Mie scattering at `coord` in `cut` (phase not applied;
    /// the camera slice ignores `u_mu_s`).
    fn scattering(&mut self, cuts: &Cuts, cut: Cut, coord: &CutCoordX8) -> (Vec3x8, Vec3x8);
    /// Transmittance T at texture coordinate u in `row`.
    fn transmittance(&mut self, cuts: &Cuts, row: Row, u: f32x8) -> Vec3x8;
    /// Optical depth τ at texture coordinate u in `row`.
    fn optical_depth(&mut self, cuts: &Cuts, row: Row, u: f32x8) -> Vec3x8;
    /// Irradiance-table value at the ground at texture coordinate u.
    fn irradiance(&mut self, cuts: &Cuts, u: f32x8) -> Vec3x8;
}

/// Reads the tables (the real-time path).
#[derive(Clone, Copy, Debug, Default)]
pub struct DirectReads;

impl TableReads for DirectReads {
    #[inline(always)]
    fn scattering(&mut self, cuts: &Cuts, cut: Cut, coord: &CutCoordX8) -> (Vec3x8, Vec3x8) {
        match (cut, cuts.camera) {
            (Cut::Camera, Some(slice)) => slice.sample_x8(coord),
            (Cut::Ground, _) => cuts.ground.sample_x8(coord),
            // The camera's rays start at the top when it has no slice.
            (Cut::Top, _) | (Cut::Camera, None) => cuts.top.sample_x8(coord),
        }
    }
    #[inline(always)]
    fn transmittance(&mut self, cuts: &Cuts, row: Row, u: f32x8) -> Vec3x8 {
        cuts.transmittance_row(row).transmittance_x8(u)
    }
    #[inline(always)]
    fn optical_depth(&mut self, cuts: &Cuts, row: Row, u: f32x8) -> Vec3x8 {
        cuts.transmittance_row(row).optical_depth_x8(u)
    }
    #[inline(always)]
    fn irradiance(&mut self, cuts: &Cuts, u: f32x8) -> Vec3x8 {
        cuts.irradiance_ground.sample_x8(u)
    }
}

/// One table read of a packet, with its coordinates.
#[derive(Clone, Copy, Debug)]
pub enum Read {
    Scattering(Cut, CutCoordX8),
    Transmittance(Row, f32x8),
    OpticalDepth(Row, f32x8),
    Irradiance(f32x8),
}

/// Reads the tables and records every read in order.
#[derive(Clone, Debug, Default)]
pub struct RecordedReads {
    pub reads: Vec<Read>,
}

impl TableReads for RecordedReads {
    fn scattering(&mut self, cuts: &Cuts, cut: Cut, coord: &CutCoordX8) -> (Vec3x8, Vec3x8) {
        self.reads.push(Read::Scattering(cut, *coord));
        DirectReads.scattering(cuts, cut, coord)
    }
    fn transmittance(&mut self, cuts: &Cuts, row: Row, u: f32x8) -> Vec3x8 {
        self.reads.push(Read::Transmittance(row, u));
        DirectReads.transmittance(cuts, row, u)
    }
    fn optical_depth(&mut self, cuts: &Cuts, row: Row, u: f32x8) -> Vec3x8 {
        self.reads.push(Read::OpticalDepth(row, u));
        DirectReads.optical_depth(cuts, row, u)
    }
    fn irradiance(&mut self, cuts: &Cuts, u: f32x8) -> Vec3x8 {
        self.reads.push(Read::Irradiance(u));
        DirectReads.irradiance(cuts, u)
    }
}
