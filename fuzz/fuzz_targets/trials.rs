//! cargo-fuzz entry point; the input type and the property are in `../bodies/trials.rs`.
#![no_main]

#[path = "../bodies/trials.rs"]
mod body;

libfuzzer_sys::fuzz_target!(|input: body::Input| body::check(input));
