//! cargo-fuzz entry point; the input type and the property are in `../bodies/spectral.rs`.
#![no_main]

#[path = "../bodies/spectral.rs"]
mod body;

libfuzzer_sys::fuzz_target!(|input: body::Input| body::check(input));
