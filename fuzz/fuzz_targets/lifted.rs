//! cargo-fuzz entry point; the input type and the property are in `../bodies/lifted.rs`.
#![no_main]

#[path = "../bodies/lifted.rs"]
mod body;

libfuzzer_sys::fuzz_target!(|input: body::Input| body::check(input));
