//! Where the PPO update's matrix products spend their time: each of the 16 `gemm` calls of one
//! minibatch (actor and critic, forward, dW and dX), in the strides `grad.rs` passes, timed alone.
//!
//! ```text
//! RAYON_NUM_THREADS=1 cargo run --release -p ppo --example update_products [-- 256 94 64 2]
//! ```
//!
//! Arguments: minibatch rows, observation width, hidden width, action width (learner S's shapes
//! by default). Each call is timed as the median of 2001 repetitions, between two timings of a 512³
//! product (the median of 31 each), whose mean rate is the column "of the 512³ rate"; the last column is its share
//! of one minibatch's products, and the footer scales the minibatch to a 200k-step run's 7 840.

use std::time::Instant;

/// One product as `grad.rs` calls [`ppo::matmul`]: C (m×n, row-major) = A·B, A and B given by
/// (row, column) strides.
struct Call {
    what: String,
    m: usize,
    n: usize,
    k: usize,
    a: (usize, usize),
    b: (usize, usize),
}

fn time(call: &Call, reps: usize) -> f64 {
    let (a, b) = (vec![0.01f32; call.m * call.k], vec![0.02f32; call.k * call.n]);
    let mut c = vec![0.0f32; call.m * call.n];
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        ppo::matmul(call.m, call.n, call.k, &mut c, &a, call.a.0, call.a.1, &b, call.b.0, call.b.1);
        times.push(t0.elapsed().as_secs_f64());
    }
    std::hint::black_box(&c);
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    let arg = |i: usize, default: usize| std::env::args().nth(i).map_or(default, |a| a.parse().expect("a whole number"));
    let (rows, obs, hidden, act) = (arg(1, 256), arg(2, 94), arg(3, 64), arg(4, 2));
    let mut calls = Vec::new();
    for (net, out_last) in [("actor", act), ("critic", 1)] {
        let widths = [obs, hidden, hidden, out_last];
        for l in 0..3 {
            let (inp, out) = (widths[l], widths[l + 1]);
            // Y = X Wᵀ: X row-major (rows × inp), Wᵀ of W [out][inp]
            calls.push(Call { what: format!("{net} L{l} forward"), m: rows, n: out, k: inp, a: (inp, 1), b: (1, inp) });
        }
        for l in (0..3).rev() {
            let (inp, out) = (widths[l], widths[l + 1]);
            // dW = dYᵀ X
            calls.push(Call { what: format!("{net} L{l} dW"), m: out, n: inp, k: rows, a: (1, out), b: (inp, 1) });
            if l > 0 {
                // dX = dY W
                calls.push(Call { what: format!("{net} L{l} dX"), m: rows, n: inp, k: out, a: (out, 1), b: (inp, 1) });
            }
        }
    }
    // A large square product, timed just before and just after each call: what one core sustains
    // at that moment (this VM's speed drifts within minutes), for the ratio.
    let big = Call { what: "512³".into(), m: 512, n: 512, k: 512, a: (512, 1), b: (512, 1) };
    let rate = || 2.0 * 512f64.powi(3) / time(&big, 31) / 1e9;
    let mut timed = Vec::new();
    for c in &calls {
        let before = rate();
        let t = time(c, 2001);
        timed.push((t, 2.0 * (c.m * c.n * c.k) as f64, 0.5 * (before + rate())));
    }
    let total: f64 = timed.iter().map(|t| t.0).sum();
    println!("| product | m × n × k | µs | GFLOPS | of the 512³ rate beside it | share |\n|---|---|---|---|---|---|");
    for (c, (t, flops, peak)) in calls.iter().zip(&timed) {
        let g = flops / t / 1e9;
        println!(
            "| {} | {} × {} × {} | {:.2} | {g:.1} | {:.0} % | {:.1} % |",
            c.what,
            c.m,
            c.n,
            c.k,
            t * 1e6,
            100.0 * g / peak,
            100.0 * t / total
        );
    }
    let flops: f64 = timed.iter().map(|t| t.1).sum();
    // the floor of these products: each at the rate measured beside it
    let floor: f64 = timed.iter().map(|(_, f, peak)| f / (peak * 1e9)).sum();
    let peak = flops / floor / 1e9;
    println!(
        "\none minibatch: {:.1} µs, {:.1} GFLOPS ({:.0} % of the 512³ rates beside them, {peak:.1} GFLOPS on average); × 7840 minibatches (a 200k-step run of learner S) = {:.2} s",
        total * 1e6,
        flops / total / 1e9,
        100.0 * flops / total / 1e9 / peak,
        total * 7840.0
    );
}
