//! The table reads of packet shading behind a trait, so that a frame's reads can be recorded
//! and replayed alone: the `roofline` path of `skyscatter bench`, which does for every pixel
//! the same table taps and blends at the same coordinates as the real frame and nothing else
//! (no ray math, no mappings, no tone mapping), measures how close a frame is to the cost of
//! its irreducible work.

use super::packet::PacketCamera;
use super::shade::Scene;
use crate::mapping::TableSizes;
use crate::simd::gather::{linear_lanes_x8, sample_slab_x8, sample_slice_x8};
use crate::simd::mapping::CutCoordX8;
use crate::simd::transmittance_uv_x8;
use crate::simd::{RadiusX8, ShellX8};
use crate::tables::lanes::{CameraSlice, LaneRow, ScatteringSlab};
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
    pub transmittance_start: &'a LaneRow,
    pub transmittance_ground: &'a LaneRow,
    pub irradiance_ground: &'a LaneRow,
}

impl<'a> Cuts<'a> {
    /// The cuts of `scene` with the camera's slice and transmittance row.
    pub fn new(
        scene: &'a Scene,
        camera: Option<&'a CameraSlice>,
        transmittance_start: &'a LaneRow,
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
}

/// Where packet shading gets its table values from.
pub trait TableReads {
    /// Combined scattering and single Mie scattering at `coord` in `cut` (phase not applied;
    /// the camera slice ignores `u_mu_s`).
    fn scattering(&mut self, cuts: &Cuts, cut: Cut, coord: &CutCoordX8)
        -> ([f32x8; 3], [f32x8; 3]);
    /// Transmittance-table value at texture coordinate u in `row`.
    fn transmittance(&mut self, cuts: &Cuts, row: Row, u: f32x8) -> [f32x8; 3];
    /// Irradiance-table value at the ground at texture coordinate u.
    fn irradiance(&mut self, cuts: &Cuts, u: f32x8) -> [f32x8; 3];

    /// T(r, mu) to the top with r the radius of `row`: the transmittance mapping, then
    /// [`Self::transmittance`].
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn transmittance_to_top(
        &mut self,
        shell: &ShellX8,
        sizes: &TableSizes,
        cuts: &Cuts,
        row: Row,
        r: impl Into<RadiusX8>,
        mu: f32x8,
    ) -> [f32x8; 3] {
        let (u, _) = transmittance_uv_x8(shell, sizes, r, mu);
        self.transmittance(cuts, row, u)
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
        coord: &CutCoordX8,
    ) -> ([f32x8; 3], [f32x8; 3]) {
        match (cut, cuts.camera) {
            (Cut::Camera, Some(slice)) => sample_slice_x8(slice, coord),
            (Cut::Ground, _) => sample_slab_x8(cuts.ground, coord),
            // The camera's rays start at the top when it has no slice.
            (Cut::Top, _) | (Cut::Camera, None) => sample_slab_x8(cuts.top, coord),
        }
    }
    #[inline(always)]
    fn transmittance(&mut self, cuts: &Cuts, row: Row, u: f32x8) -> [f32x8; 3] {
        match row {
            Row::Start => linear_lanes_x8(cuts.transmittance_start, u),
            Row::Ground => linear_lanes_x8(cuts.transmittance_ground, u),
        }
    }
    #[inline(always)]
    fn irradiance(&mut self, cuts: &Cuts, u: f32x8) -> [f32x8; 3] {
        linear_lanes_x8(cuts.irradiance_ground, u)
    }
}

/// One table read of a packet, with its coordinates.
#[derive(Clone, Copy, Debug)]
pub enum Read {
    Scattering(Cut, CutCoordX8),
    Transmittance(Row, f32x8),
    Irradiance(f32x8),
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
        coord: &CutCoordX8,
    ) -> ([f32x8; 3], [f32x8; 3]) {
        self.reads.push(Read::Scattering(cut, *coord));
        DirectReads.scattering(cuts, cut, coord)
    }
    fn transmittance(&mut self, cuts: &Cuts, row: Row, u: f32x8) -> [f32x8; 3] {
        self.reads.push(Read::Transmittance(row, u));
        DirectReads.transmittance(cuts, row, u)
    }
    fn irradiance(&mut self, cuts: &Cuts, u: f32x8) -> [f32x8; 3] {
        self.reads.push(Read::Irradiance(u));
        DirectReads.irradiance(cuts, u)
    }
}

/// Replays recorded reads (one list per band of the frame, bands shared by rayon as in the
/// frame) on `scene`'s tables with the frame's camera cuts, and returns the sum of every
/// value read, so that none of the work can be optimised away.
pub fn replay(scene: &Scene, camera: &PacketCamera, bands: &[RecordedReads]) -> f32 {
    let cuts = Cuts::new(scene, camera.slice.as_ref(), &camera.transmittance_row);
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
                    Read::Transmittance(row, u) => reads.transmittance(&cuts, *row, *u),
                    Read::Irradiance(u) => reads.irradiance(&cuts, *u),
                };
                sum += values[0] + values[1] + values[2];
            }
            sum.reduce_add()
        })
        .sum()
}
