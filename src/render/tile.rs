//! The size of the tiles a frame is shaded in ([`super::frame`]) and that a reduced shading
//! rate fills ([`super::coarse`]).

use super::packet::MAX_PACKETS;

/// Tile width in pixels (8 packets of 8 lanes: a tile row is shaded as one batch of
/// [`MAX_PACKETS`]).
pub const TILE_WIDTH: usize = 8 * MAX_PACKETS;
/// Tile height in pixels.
pub const TILE_HEIGHT: usize = 16;
