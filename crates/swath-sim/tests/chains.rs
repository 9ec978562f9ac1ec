//! Long chains (issue 5, docs/chains.md): the key numbers of the study, on short runs.

use swath_sim::chains::{ChainRun, Information, Wheels, longest_chain_in_turn};

/// With ideal information the feed-forward of the predecessor's (v, ω) keeps robot 2's
/// disturbance from travelling: robots 3, 4, … start at their equilibria behind it and stay
/// there to rounding error (coordinates up to 60 units, so ~1e-14), while robot 2 corrects an
/// offset of 0.3 × 0.2 × 0.1 rad.
#[test]
fn ideal_information_keeps_the_disturbance_at_robot_2() {
    let peaks = ChainRun { followers: 30, duration: 10.0, ..ChainRun::default() }.run().unwrap();
    assert!(peaks[0].d_err > 0.2 && peaks[0].beta_err > 0.03, "{:?}", peaks[0]);
    for p in &peaks[1..] {
        assert!(p.d_err < 1e-12 && p.beta_err < 1e-12 && p.gamma < 1e-12, "{p:?}");
    }
}

/// Information flows one way and each robot's noise has its own stream, so a chain's first
/// robots do the same whatever follows them: a short chain is an exact prefix of a longer one.
#[test]
fn a_short_chain_is_an_exact_prefix_of_a_long_one() {
    for information in [Information::Ideal, Information::Limited] {
        let short = ChainRun { followers: 4, duration: 3.0, information, ..ChainRun::default() };
        let long = ChainRun { followers: 12, ..short };
        assert_eq!(short.run().unwrap()[..], long.run().unwrap()[..4], "{information:?}");
    }
}

/// With latency, noise and loss the errors grow along the chain: over 10 s, robot 21's peak
/// distance error is more than 100 times robot 3's (docs/chains.md: 8.9e-3 at robot 3, 5.1 at
/// robot 21 over 40 s; the chain is broken there).
#[test]
fn limited_information_errors_grow_along_the_chain() {
    let run =
        ChainRun { followers: 20, duration: 10.0, information: Information::Limited, ..ChainRun::default() };
    let peaks = run.outcome().unwrap().peaks;
    let (third, last) = (peaks[1], peaks[19]);
    assert_eq!(last.robot, 21);
    assert!(last.d_err > 100.0 * third.d_err, "robot 3 {third:?}, robot 21 {last:?}");
}

/// In a steady turn follower i drives at v₁ + (i − 1)Lω₁: with v₁ = 1, ω₁ = 0.05, L = 2,
/// b = 0.5 and a wheel limit of 2, robot i's faster wheel runs at 1 + 0.1(i − 1) + 0.0125, so
/// robots up to 10 hold the turn (1.9125) and robot 11 (2.0125) saturates at once. The robots
/// before it stay at equilibrium to rounding error; the closed form gives 9 followers.
#[test]
fn wheel_limit_bounds_a_chain_in_a_steady_turn() {
    let wheels = Wheels { wheel_base: 0.5, max_wheel_speed: 2.0 };
    let run = ChainRun {
        followers: 15,
        duration: 2.0,
        leader_turn_rate: 0.05,
        perturb_first: false,
        wheels: Some(wheels),
        ..ChainRun::default()
    };
    let bound = longest_chain_in_turn(1.0, 0.05, wheels).unwrap();
    assert_eq!(bound, 9);
    let peaks = run.run().unwrap();
    let first = peaks.iter().find(|p| p.saturated_at.is_some()).unwrap();
    assert_eq!((first.robot, first.saturated_at), (bound + 2, Some(0.0)));
    for p in &peaks[..bound] {
        assert!(p.saturated_at.is_none() && p.d_err < 1e-12, "{p:?}");
    }
    // It falls behind: Δβ 0.012 after 2 s.
    assert!(first.beta_err > 1e-3, "{first:?}");
}

/// The same bound at scale: 1 000 followers at ω₁ = 6e-4 hold up to robot
/// 1 + ⌊(2 − 1 − 1.5e-4) / 1.2e-3⌋ = 834, and robot 835 is the first to saturate.
#[test]
fn wheel_limit_bound_holds_for_a_chain_of_1000() {
    let wheels = Wheels { wheel_base: 0.5, max_wheel_speed: 2.0 };
    let run = ChainRun {
        followers: 1000,
        duration: 0.05,
        leader_turn_rate: 6e-4,
        perturb_first: false,
        wheels: Some(wheels),
        ..ChainRun::default()
    };
    assert_eq!(longest_chain_in_turn(1.0, 6e-4, wheels), Some(833));
    let peaks = run.run().unwrap();
    let first = peaks.iter().find(|p| p.saturated_at.is_some()).map(|p| p.robot);
    assert_eq!(first, Some(835));
}
