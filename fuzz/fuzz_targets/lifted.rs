//! Lifted operators from any Markov parameters or plant, applied to any vector: Ok or Err,
//! never a panic, never a non-finite Ok.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use poilc_rs::lifted::{LiftedOperator, Method};
use poilc_rs::StateSpace;

#[derive(Arbitrary, Debug)]
struct Input {
    g: Vec<f64>,
    method: u8,
    x: Vec<f64>,
    a: [f64; 4],
    b: [f64; 2],
    c: [f64; 2],
    horizon: u16,
}

fuzz_target!(|input: Input| {
    let method = match input.method % 3 {
        0 => Method::Fft,
        1 => Method::Dense,
        _ => Method::Recursion,
    };
    let g: Vec<f64> = input.g.iter().copied().take(2048).collect();
    let mut ops = Vec::new();
    if let Ok(op) = LiftedOperator::from_markov(&g, method) {
        ops.push(op);
    }
    if let Ok(plant) = StateSpace::new(&input.a, &input.b, &input.c, 0.0, None) {
        if let Ok(op) = LiftedOperator::from_plant(&plant, input.horizon as usize % 2048) {
            ops.push(op);
        }
    }
    for op in &ops {
        for result in [op.matvec(&input.x), op.rmatvec(&input.x)] {
            if let Ok(y) = result {
                assert!(y.iter().all(|v| v.is_finite()));
                assert_eq!(y.len(), input.x.len());
            }
        }
    }
});
