//! Unchecked reads of table texels: the crate's only `unsafe fn`s (the other `unsafe` code
//! is [`super::codes`]' AVX2 intrinsics, which read no memory). Each is an
//! `unsafe fn` whose contract the samplers of [`super::lanes`] meet by construction: their
//! tables have private sizes checked against their data when built, and every tap index they
//! form is clamped into the table first (docs/ARCHITECTURE.md, § Lane layouts and soundness).
#![deny(unsafe_op_in_unsafe_fn)]

/// The element `i` of `data`, without a bounds check (debug builds check it).
///
/// # Safety
/// `i < data.len()`.
#[inline(always)]
pub unsafe fn read_unchecked<T: Copy>(data: &[T], i: usize) -> T {
    debug_assert!(i < data.len(), "element {i} of {}", data.len());
    // SAFETY: the caller guarantees `i < data.len()`.
    unsafe { *data.get_unchecked(i) }
}
