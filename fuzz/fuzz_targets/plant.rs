//! cargo-fuzz entry point; the input type and the property are in `../bodies/plant.rs`.
#![no_main]

#[path = "../bodies/plant.rs"]
mod body;

libfuzzer_sys::fuzz_target!(|input: body::Input| body::check(input));
