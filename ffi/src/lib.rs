//! Hand-written FFI bindings to ARPACK (Debian's `libarpack2-dev`, arpack-ng) for stimshell's
//! stability analysis: `dsaupd_`/`dseupd_` (symmetric, shift-invert) behind a safe wrapper.
//!
//! This crate is the skeleton of that binding: the bindings, the `build.rs` that links the
//! system library (with a message naming the package when it is missing) and their tests come
//! with the stability issue. Nothing here is used yet.
