//! The size of the tiles a frame is shaded in ([`super::frame`]) and that a reduced shading
//! rate fills ([`super::coarse`]).

use super::packet::MAX_PACKETS;

/// Tile width in pixels (8 packets of 8 lanes: a tile row is shaded as one batch of
/// [`MAX_PACKETS`]).
pub const TILE_WIDTH: usize = 8 * MAX_PACKETS;
/// Tile height in pixels.
pub const TILE_HEIGHT: usize = 16;

/// Side in pixels of the square cells into which a reduced shading rate cuts a tile with an
/// edge (`Frame::plan_edge_tile`), so that the band of pixels shaded at full rate follows the
/// edge instead of whole tiles.
pub const EDGE_CELL: usize = 8;

/// Pixels around a cell within which an edge makes it shaded at full rate, for pixels as
/// large as [`EDGE_CELL_MARGIN_PIXEL`] or larger: the radiance changes fastest next to the
/// horizon and the limb (the haze band, the limb's glow), where the interpolation would miss
/// it. Smaller pixels get a margin smaller in proportion (`frame::edge_cell_margin`).
pub const EDGE_CELL_MARGIN: usize = 16;

/// The pixel size, on the image plane at distance 1, down to which the margin is
/// [`EDGE_CELL_MARGIN`] pixels: that of a 720-pixel-high frame with 90° of vertical field of
/// view (`2·tan 45°/720`).
pub const EDGE_CELL_MARGIN_PIXEL: f64 = 2.0 / 720.0;
