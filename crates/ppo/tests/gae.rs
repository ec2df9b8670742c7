//! GAE(λ) against hand-computed values, including terminated vs truncated steps.

use ppo::{BufferStep, Error, RolloutBuffer};

fn tr<'a>(obs: &'a [f32], act: &'a [f32], v: f32, r: f32, term: bool, trunc: bool, fv: Option<f32>) -> BufferStep<'a> {
    BufferStep { obs, raw_action: act, log_prob: 0.0, value: v, reward: r, terminated: term, truncated: trunc, final_value: fv }
}

#[test]
fn gae_hand_computed_terminated_truncated_and_bootstrap() {
    let (g, l) = (0.9f32, 0.8f32);
    let o = [0.0f32];
    let a = [0.0f32];
    let mut buf = RolloutBuffer::new(1, 1, 1).unwrap();
    // Episode 1: two steps, truncated at the second (bootstrap with V(s_T) = 5).
    buf.push(0, tr(&o, &a, 1.0, 1.0, false, false, None)).unwrap();
    buf.push(0, tr(&o, &a, 2.0, 2.0, false, true, Some(5.0))).unwrap();
    // Episode 2: terminated after one step (no bootstrap).
    buf.push(0, tr(&o, &a, 3.0, 10.0, true, false, None)).unwrap();
    // Episode 3: still running at the buffer's end; V(next obs) = 4.
    buf.push(0, tr(&o, &a, 0.5, 1.0, false, false, None)).unwrap();
    buf.push(0, tr(&o, &a, 1.5, 0.0, false, false, None)).unwrap();
    assert!(matches!(buf.compute_gae(g, l), Err(Error::Buffer(_))), "unfinished stream must be refused");
    buf.finish(&[4.0]).unwrap();
    let b = buf.compute_gae(g, l).unwrap();

    // By hand.
    let d1 = 2.0 + g * 5.0 - 2.0; // truncated: bootstrap V(s_T)
    let d0 = 1.0 + g * 2.0 - 1.0;
    let d2 = 10.0 - 3.0; // terminated: no bootstrap
    let d4 = 0.0 + g * 4.0 - 1.5;
    let d3 = 1.0 + g * 1.5 - 0.5;
    let want = [d0 + g * l * d1, d1, d2, d3 + g * l * d4, d4];
    for (got, want) in b.advantages.iter().zip(want) {
        assert!((got - want).abs() < 1e-5, "{:?} vs {want:?}", b.advantages);
    }
    let values = [1.0, 2.0, 3.0, 0.5, 1.5];
    for i in 0..5 {
        assert!((b.returns[i] - (want[i] + values[i])).abs() < 1e-5);
    }
    // Treating the truncation as terminal (CleanRL's shortcut) would give a different answer.
    assert!((b.advantages[1] - (2.0 - 2.0)).abs() > 1.0);
}

#[test]
fn gae_multiple_envs_are_independent_streams() {
    let mut buf = RolloutBuffer::new(2, 1, 1).unwrap();
    for t in 0..3 {
        buf.push_batch(&[0.0, 1.0], &[0.0, 0.0], &[0.0, 0.0], &[1.0, 2.0], &[1.0, 0.5], &[t == 2, false], &[false, false], &[None, None])
            .unwrap();
    }
    buf.finish(&[0.0, 7.0]).unwrap();
    let b = buf.compute_gae(0.5, 1.0).unwrap();
    assert_eq!(b.len(), 6);
    // Env 0 (stream-major first): r=1, V=1, terminated at t=2.
    assert!((b.advantages[2] - 0.0).abs() < 1e-6); // 1 - 1
    assert!((b.advantages[1] - 0.5).abs() < 1e-6); // δ = 1 + .5 - 1 = .5, + .5·0
                                                   // Env 1: last step bootstraps with 7: δ = .5 + 3.5 - 2 = 2.
    assert!((b.advantages[5] - 2.0).abs() < 1e-6);
    assert!((b.advantages[4] - (-0.5 + 0.5 * 2.0)).abs() < 1e-6);
}

#[test]
fn buffer_rejects_bad_input() {
    let mut buf = RolloutBuffer::new(2, 3, 1).unwrap();
    let ok = |buf: &mut RolloutBuffer, obs: &[f32], r: &[f32], tr: &[bool], fv: &[Option<f32>]| {
        buf.push_batch(obs, &[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0], r, &[false, false], tr, fv)
    };
    let obs = [0.0f32; 6];
    assert!(matches!(ok(&mut buf, &obs[..5], &[0.0, 0.0], &[false, false], &[None, None]), Err(Error::BadWidth { .. })));
    assert!(matches!(ok(&mut buf, &obs[..3], &[0.0], &[false], &[None]), Err(Error::LengthMismatch { .. })));
    assert!(matches!(
        ok(&mut buf, &obs, &[0.0, f32::NAN], &[false, false], &[None, None]),
        Err(Error::NonFinite { what: "rewards", index: 1, .. })
    ));
    let mut nan_obs = obs;
    nan_obs[4] = f32::INFINITY;
    assert!(matches!(
        ok(&mut buf, &nan_obs, &[0.0, 0.0], &[false, false], &[None, None]),
        Err(Error::NonFinite { what: "observations", index: 4, .. })
    ));
    assert!(matches!(ok(&mut buf, &obs, &[0.0, 0.0], &[false, true], &[None, None]), Err(Error::Buffer(_))));
    assert!(buf.is_empty(), "rejected batches must not be stored");
    assert!(matches!(buf.finish(&[0.0]), Err(Error::LengthMismatch { .. })));
    assert!(matches!(buf.compute_gae(0.9, 0.9), Err(Error::Buffer(_))));
    let t = BufferStep {
        obs: &[0.0; 2],
        raw_action: &[0.0],
        log_prob: 0.0,
        value: 0.0,
        reward: 0.0,
        terminated: false,
        truncated: false,
        final_value: None,
    };
    assert!(matches!(buf.push(0, t), Err(Error::LengthMismatch { .. })));
    assert!(matches!(buf.push(5, BufferStep { obs: &[0.0; 3], ..t }), Err(Error::Buffer(_))));
}
