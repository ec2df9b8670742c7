//! Checks `ppo::tanh` on all 2³² f32 inputs: the branch-free lanes against the reference port, and
//! the reference against the platform's `tanhf` (glibc 2.36's on the reference machine). Then the
//! cost per value of each, median of 5 passes over 2²⁴ values of a hidden layer's range.
//!
//! ```text
//! cargo run --release -p ppo --example tanh_exhaustive
//! ```

use std::time::Instant;

use ppo::tanh::{tanh, tanh_lanes};

fn same(a: f32, b: f32) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn main() {
    const CHUNK: u64 = 1 << 20;
    let t0 = Instant::now();
    let (mut lanes_off, mut libm_off) = (0u64, 0u64);
    let mut first: Option<(f32, f32, f32, f32)> = None;
    let mut buf = vec![0f32; CHUNK as usize];
    for start in (0..1u64 << 32).step_by(CHUNK as usize) {
        for (i, v) in buf.iter_mut().enumerate() {
            *v = f32::from_bits((start + i as u64) as u32);
        }
        let xs = buf.clone();
        tanh_lanes(&mut buf);
        for (&x, &y) in xs.iter().zip(&buf) {
            let r = tanh(x);
            let l = x.tanh();
            let (a, b) = (!same(r, y), !same(r, l));
            lanes_off += a as u64;
            libm_off += b as u64;
            if (a || b) && first.is_none() {
                first = Some((x, r, y, l));
            }
        }
    }
    println!("all 2^32 inputs in {:.0} s", t0.elapsed().as_secs_f64());
    println!("lanes != reference: {lanes_off}");
    println!("reference != platform tanhf: {libm_off}");
    if let Some((x, r, y, l)) = first {
        println!("first difference: x {x:e} ({:#010x}), reference {r:e}, lanes {y:e}, tanhf {l:e}", x.to_bits());
    }

    // A hidden layer's pre-activations: spread over (-4, 4), as in a trained policy.
    let n = 1usize << 24;
    let xs: Vec<f32> = (0..n).map(|i| ((i as f32 * 0.618_034).fract() - 0.5) * 8.0).collect();
    let median = |f: &mut dyn FnMut(&mut [f32])| {
        let mut times: Vec<f64> = (0..5)
            .map(|_| {
                let mut ys = xs.clone();
                let t = Instant::now();
                f(&mut ys);
                std::hint::black_box(&ys);
                t.elapsed().as_secs_f64() * 1e9 / n as f64
            })
            .collect();
        times.sort_by(f64::total_cmp);
        times[2]
    };
    let libm = median(&mut |ys| ys.iter_mut().for_each(|v| *v = v.tanh()));
    let reference = median(&mut |ys| ys.iter_mut().for_each(|v| *v = tanh(*v)));
    let lanes = median(&mut |ys| tanh_lanes(ys));
    println!("ns per value (median of 5 passes over 2^24): platform tanhf {libm:.2}, reference port {reference:.2}, lanes {lanes:.2} ({:.1}x tanhf)", libm / lanes);
}
