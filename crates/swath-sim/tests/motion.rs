//! The motion model in the loop: with exact arcs a formation in a steady turn stays at its
//! equilibrium to rounding error; with forward Euler steps (`integration = "euler"`, for
//! reproducing the paper) each follower settles at an error proportional to dt that grows with
//! the turn rate on either side of the turn: the mechanism of the paper's peaks (docs/peaks.md).

use swath_sim::metrics::Metrics;
use swath_sim::scenario::load_text;
use swath_sim::sim::Simulation;

/// A scripted leader turning at a constant rate from the start, two followers on its right,
/// starting at their equilibrium.
const TURN: &str = r#"
name = "steady-turn"
duration = 60.0
dt = 0.01

[leader]
mode = "scripted"
start = [0.0, 0.0, 0.0]
commands = [[0.0, 1.0, 0.1]]

[formation]
followers = 2
spacing = 4.0
side = "right"

[metrics]
settle_time = 30.0
"#;

fn run(overrides: &[String]) -> Metrics {
    let (scenario, _) = load_text(TURN, overrides, None).expect("valid scenario");
    Simulation::new(scenario).unwrap().run(&mut ()).unwrap()
}

/// Largest steady |γ| over the followers, and the largest steady |Δβ|.
fn angle_errors(omega: f64, integration: &str, dt: f64) -> (f64, f64) {
    let m = run(&[
        format!("leader.commands=[[0.0, 1.0, {omega}]]"),
        format!("integration=\"{integration}\""),
        format!("dt={dt}"),
    ]);
    let gamma = m.followers.iter().map(|f| f.gamma.max).fold(0.0, f64::max);
    let beta = m.followers.iter().map(|f| f.beta_err.max).fold(0.0, f64::max);
    (gamma, beta)
}

#[test]
fn exact_arcs_keep_a_turning_formation_at_its_equilibrium() {
    for omega in [0.1, -0.1, 0.2] {
        let (gamma, beta) = angle_errors(omega, "exact", 0.01);
        assert!(gamma < 1e-12 && beta < 1e-12, "ω = {omega}: γ {gamma}, Δβ {beta}");
    }
}

/// The error of an Euler step is v ω dt²/2 per period, corrected every period: the settled
/// error is first order in dt (twice dt, twice the error, to 5 %).
#[test]
fn euler_errors_are_proportional_to_dt() {
    for omega in [0.1, -0.1] {
        let (g1, b1) = angle_errors(omega, "euler", 0.01);
        let (g2, b2) = angle_errors(omega, "euler", 0.02);
        assert!(g1 > 1e-6, "ω = {omega}: γ {g1}");
        for (name, r) in [("γ", g2 / g1), ("Δβ", b2 / b1)] {
            assert!((r - 2.0).abs() < 0.1, "ω = {omega}: {name} ratio {r}");
        }
    }
}

/// Whichever side of the turn the followers are on (outside for ω > 0, the leader turning
/// left away from them; inside for ω < 0), a sharper turn gives a larger error: on the
/// ellipse that is its ends, on the sine its crests, where the paper has its peaks.
#[test]
fn euler_errors_grow_with_the_turn_rate_on_either_side() {
    for sign in [1.0, -1.0] {
        let (gentle, _) = angle_errors(0.05 * sign, "euler", 0.01);
        let (sharp, _) = angle_errors(0.1 * sign, "euler", 0.01);
        assert!(sharp > 1.5 * gentle, "ω sign {sign}: {sharp} against {gentle}");
    }
}
