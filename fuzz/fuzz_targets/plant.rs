//! Any matrices, any horizon: constructing a plant and using it returns Ok or Err, never
//! panics, and what it returns is finite.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use poilc_rs::StateSpace;

#[derive(Arbitrary, Debug)]
struct Input {
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: f64,
    dt: Option<f64>,
    continuous: bool,
    horizon: u16,
    x0: Vec<f64>,
    u: Vec<f64>,
}

fuzz_target!(|input: Input| {
    let n = input.horizon as usize % 512;
    let plant = if input.continuous {
        StateSpace::from_continuous(&input.a, &input.b, &input.c, input.d, input.dt.unwrap_or(1e-3))
    } else {
        StateSpace::new(&input.a, &input.b, &input.c, input.d, input.dt)
    };
    let Ok(plant) = plant else { return };
    let _ = plant.relative_degree();
    if let Ok(g) = plant.markov_parameters(n) {
        assert!(g.iter().all(|v| v.is_finite()));
        assert_eq!(g.len(), n);
    }
    if let Ok(d) = plant.free_response(&input.x0, n) {
        assert!(d.iter().all(|v| v.is_finite()));
    }
    if let Ok(y) = plant.simulate(&input.u, &input.x0) {
        assert!(y.iter().all(|v| v.is_finite()));
        assert_eq!(y.len(), input.u.len());
    }
});
