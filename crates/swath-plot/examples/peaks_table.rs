//! Writes docs/peaks.md: the paper's two cases with one limitation switched on at a time, and
//! where each follower's angle errors peak.
//!
//! `cargo run --release -p swath-plot --example peaks_table > docs/peaks.md`

use std::f64::consts::FRAC_PI_2;
use std::fmt::Write as _;

use swath_core::follower::{Command, FollowerGains, FollowerLaw, PredecessorMessage, Side};
use swath_core::math::Pose;
use swath_plot::peaks::{PeakReport, Place, Signal, TrackRecorder, analyse};
use swath_plot::report::format_number as f;
use swath_sim::motion::Integration;
use swath_sim::scenario::load;
use swath_sim::sensing::{true_alpha, true_relative};
use swath_sim::sim::Simulation;

/// Errors below this are rounding: the ideal runs stay below 1e-12.
const ROUNDING: f64 = 1e-9;

/// The override that switches the motion model to forward Euler steps.
const EULER: &str = "integration=\"euler\"";

struct Row {
    label: &'static str,
    overrides: &'static [&'static str],
}

struct Case {
    title: &'static str,
    base: &'static str,
    base_overrides: &'static [&'static str],
    rows: Vec<Row>,
}

fn candidates() -> Vec<Row> {
    vec![
        Row { label: "ideal", overrides: &[] },
        Row { label: "leader's wall sensors: noise σ = 0.02", overrides: &["sensing.range.noise_abs=0.02"] },
        Row {
            label: "leader's wall sensors: resolution 0.05",
            overrides: &["sensing.range.resolution=0.05"],
        },
        Row {
            label: "relative sensing every 0.1 s (held between)",
            overrides: &["sensing.relative.update_period=0.1"],
        },
        Row { label: "control period dt = 0.1 s", overrides: &["dt=0.1", "record_every=1"] },
        Row { label: "message latency 1 period", overrides: &["sensing.link.latency=1"] },
        Row { label: "message latency 10 periods", overrides: &["sensing.link.latency=10"] },
        Row {
            label: "relative range and bearing noise σ = 0.01",
            overrides: &["sensing.relative.range_noise=0.01", "sensing.relative.bearing_noise=0.01"],
        },
        Row {
            label: "wheel acceleration ≤ 3 (wheel base 1)",
            overrides: &["actuators={wheel_base=1.0,max_wheel_speed=1000.0,max_wheel_accel=3.0}"],
        },
    ]
}

fn cases() -> Vec<Case> {
    let mut convex = candidates();
    convex.extend([
        Row {
            label: "top wheel speed 2.15, clipped per wheel",
            overrides: &["actuators={wheel_base=1.0,max_wheel_speed=2.15,saturation=\"per_wheel\"}"],
        },
        Row {
            label: "top wheel speed 1.7, curvature kept",
            overrides: &["actuators={wheel_base=1.0,max_wheel_speed=1.7,saturation=\"keep_curvature\"}"],
        },
        Row {
            label: "top wheel speed 2.15, curvature kept (paper-convex-limited)",
            overrides: &["actuators={wheel_base=1.0,max_wheel_speed=2.15,saturation=\"keep_curvature\"}"],
        },
        Row { label: "Euler steps, dt = 0.01 (wall sensor range 12, as paper-convex)", overrides: &[EULER] },
        Row {
            label: "**Euler steps, dt = 0.01, wall sensor range 8 (paper-convex-euler)**",
            overrides: &[EULER, "leader.wall_sensor_range=8.0"],
        },
    ]);
    let mut nonconvex = candidates();
    nonconvex.extend([
        Row {
            label: "top wheel speed 2.15, curvature kept (as paper-convex-limited)",
            overrides: &["actuators={wheel_base=1.0,max_wheel_speed=2.15,saturation=\"keep_curvature\"}"],
        },
        Row {
            label: "top wheel speed 1.3, clipped per wheel",
            overrides: &["actuators={wheel_base=1.0,max_wheel_speed=1.3,saturation=\"per_wheel\"}"],
        },
        Row {
            label: "top wheel speed 1.3, curvature kept (paper-nonconvex-limited)",
            overrides: &["actuators={wheel_base=1.0,max_wheel_speed=1.3,saturation=\"keep_curvature\"}"],
        },
        Row { label: "**Euler steps, dt = 0.01 (paper-nonconvex-euler)**", overrides: &[EULER] },
    ]);
    vec![
        Case {
            title: "The convex case: the ellipse x = 20 cos t, y = 15 + 10 sin t, d_w = 5, L = 4",
            base: "paper-convex",
            base_overrides: &["duration=280"],
            rows: convex,
        },
        Case {
            title: "The non-convex case: the sine y = 5 + 4 sin(0.1 x), d_w = 8, L = 6",
            base: "paper-nonconvex",
            base_overrides: &["duration=200", "wall.x_range=[-20.0, 230.0]"],
            rows: nonconvex,
        },
    ]
}

/// Runs `base` with `overrides` in memory; its peaks.
fn run(base: &str, overrides: &[&str]) -> Result<PeakReport, String> {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let (scenario, _) = load(base, &overrides, None).map_err(|e| e.to_string())?;
    let mut rec = TrackRecorder::new(scenario.record_every);
    Simulation::new(scenario.clone()).map_err(|e| e.to_string())?.run(&mut rec).map_err(|e| e.to_string())?;
    analyse(&scenario, &rec.track).ok_or_else(|| "no landmarks".to_owned())
}

/// `n/m` of the peaks where the paper puts them, and their places.
fn places(report: &PeakReport, robot: usize, signal: Signal) -> (String, String) {
    let Some(s) = report.signal(robot, signal) else { return ("–".into(), "–".into()) };
    if s.max < ROUNDING {
        return ("at rounding error".into(), "–".into());
    }
    let at = s.peaks.iter().filter(|p| p.place.at_paper_peak()).count();
    let list: Vec<String> = s
        .peaks
        .iter()
        .map(|p| match p.place {
            Place::Ellipse { from_end_deg, .. } => format!("{}°", f(from_end_deg)),
            Place::Sine { x, non_convex, .. } => {
                format!("{} ({})", f(x), if non_convex { "non-convex" } else { "convex" })
            }
        })
        .collect();
    (format!("{at} of {}", s.peaks.len()), list.join(", "))
}

fn table(out: &mut String, case: &Case, results: &[Result<PeakReport, String>]) {
    let ellipse = case.base == "paper-convex";
    let _ = writeln!(out, "## {}\n", case.title);
    let _ = writeln!(
        out,
        "Base: `{}` with `{}`; each row switches one limitation on. Angle errors after the settling time \
         (30 s), radians.\n",
        case.base,
        case.base_overrides.join("`, `")
    );
    if ellipse {
        out.push_str(
            "| limitation | follower | max \\|Δβ\\| | max \\|γ\\| | \\|Δβ\\| peaks within 20° of an end | \
             \\|Δβ\\| peaks, offset from the end | \\|γ\\| peaks within 20° | \\|γ\\| peaks, offset |\n|---|---|---|---|---|---|---|---|\n",
        );
    } else {
        out.push_str(
            "| limitation | follower | max \\|Δβ\\| | max \\|γ\\| | \\|Δβ\\| peaks on non-convex parts | \
             \\|Δβ\\| peaks at x | \\|γ\\| peaks on non-convex parts | \\|γ\\| peaks at x |\n|---|---|---|---|---|---|---|---|\n",
        );
    }
    for (row, result) in case.rows.iter().zip(results) {
        match result {
            Ok(report) => {
                for fp in &report.followers {
                    let max = |s: Signal| report.signal(fp.robot, s).map_or(f64::NAN, |s| s.max);
                    let (nb, pb) = places(report, fp.robot, Signal::BetaErr);
                    let (ng, pg) = places(report, fp.robot, Signal::Gamma);
                    let _ = writeln!(
                        out,
                        "| {} | R{} | {} | {} | {nb} | {pb} | {ng} | {pg} |",
                        row.label,
                        fp.robot,
                        f(max(Signal::BetaErr)),
                        f(max(Signal::Gamma))
                    );
                }
            }
            Err(e) => {
                let _ = writeln!(out, "| {} | – | {e} | | | | | |", row.label);
            }
        }
    }
    out.push('\n');
}

/// Steady `(|Δβ|, |γ|)` of the two followers of a leader on a circle of radius `radius` at
/// `speed`, turning toward the followers' side (`inside`: they are inside the turn) or away,
/// after `60 s`, with the exact hold-and-arc motion or a first-order (Euler) step of `dt`.
fn steady_turn(radius: f64, speed: f64, spacing: f64, inside: bool, euler: bool, dt: f64) -> [(f64, f64); 2] {
    let law = FollowerLaw { spacing, side: Side::Right, gains: FollowerGains { a: 2.0, b: 1.0, c: 2.0 } };
    let omega = if inside { -speed / radius } else { speed / radius };
    // At the equilibrium: each follower L to the right of the one before, same heading.
    let mut poses: Vec<Pose> = (0..3).map(|i| Pose::new(0.0, -spacing * f64::from(i), 0.0)).collect();
    let mut out = [(0.0, 0.0); 2];
    let motion = if euler { Integration::Euler } else { Integration::Exact };
    for _ in 0..(60.0 / dt).round() as u64 {
        let mut commands = vec![Command::new(speed, omega)];
        for i in 1..3 {
            let (pred, me) = (poses[i - 1], poses[i]);
            let msg = PredecessorMessage {
                v: commands[i - 1].v,
                omega: commands[i - 1].omega,
                alpha: true_alpha(pred, me),
            };
            let m = true_relative(me, pred.position());
            let e = law.errors(m, msg);
            out[i - 1] = (e.beta_err.abs(), e.gamma.abs());
            commands.push(law.command(m, msg));
        }
        for (p, c) in poses.iter_mut().zip(&commands) {
            *p = motion.step(*p, c.v, c.omega, dt);
        }
    }
    out
}

fn euler_table(out: &mut String) {
    out.push_str(
        "| turn | leader's path radius | motion | R2 \\|Δβ\\| | R2 \\|γ\\| | R3 \\|Δβ\\| | R3 \\|γ\\| |\n|---|---|---|---|---|---|---|\n",
    );
    let turns = [
        ("ellipse, at an end (followers outside)", 10.0, 1.2, 4.0, false),
        ("ellipse, top or bottom (outside)", 45.0, 1.2, 4.0, false),
        ("sine, at a crest: non-convex (followers inside)", 17.0, 1.0, 6.0, true),
        ("sine, at a trough: convex (outside)", 33.0, 1.0, 6.0, false),
    ];
    for (label, radius, speed, spacing, inside) in turns {
        let motions = [
            ("exact arcs, dt = 0.01", false, 0.01),
            ("Euler steps, dt = 0.01", true, 0.01),
            ("Euler steps, dt = 0.02", true, 0.02),
        ];
        for (motion, euler, dt) in motions {
            let e = steady_turn(radius, speed, spacing, inside, euler, dt);
            let _ = writeln!(
                out,
                "| {label} | {} | {motion} | {} | {} | {} | {} |",
                f(radius),
                f(e[0].0),
                f(e[0].1),
                f(e[1].0),
                f(e[1].1)
            );
        }
    }
    out.push('\n');
}

/// Speed follower `i` (2 or 3) needs on its outer wheel in a steady turn of the ellipse case,
/// with the leader at parameter `t` of the paper's ellipse (its path 5 outside it).
fn convex_need(t: f64, follower: u32) -> f64 {
    let (a, b, d_w, l, v, wheel_base) = (20.0_f64, 10.0_f64, 5.0, 4.0, 1.2, 1.0);
    let kappa = a * b / (a * a * t.sin().powi(2) + b * b * t.cos().powi(2)).powf(1.5);
    let radius = 1.0 / kappa + d_w;
    v * (1.0 + f64::from(follower - 1) * l / radius) + v / radius * wheel_base / 2.0
}

fn main() {
    let mut out = String::new();
    let cases = cases();
    let results: Vec<Vec<Result<PeakReport, String>>> = cases
        .iter()
        .map(|case| {
            case.rows
                .iter()
                .map(|row| {
                    let mut all: Vec<&str> = case.base_overrides.to_vec();
                    all.extend_from_slice(row.overrides);
                    run(case.base, &all)
                })
                .collect()
        })
        .collect();
    // Figures quoted in the prose, from the runs above.
    let convex = &results[0];
    let ideal_max = results
        .iter()
        .filter_map(|r| r[0].as_ref().ok())
        .flat_map(|r| r.followers.iter().flat_map(|f| f.signals.iter().map(|s| s.max)))
        .fold(0.0, f64::max);
    let offsets = |report: Option<&PeakReport>, robot: usize| -> (f64, f64) {
        let mut range = (f64::INFINITY, f64::NEG_INFINITY);
        for signal in Signal::ALL {
            for p in report.and_then(|r| r.signal(robot, signal)).map_or(&[][..], |s| &s.peaks[..]) {
                if let Place::Ellipse { from_end_deg, .. } = p.place {
                    range = (range.0.min(from_end_deg), range.1.max(from_end_deg));
                }
            }
        }
        range
    };
    let row_of = |case: &Case, name: &str| case.rows.iter().position(|r| r.label.contains(name));
    let convex_row = |name: &str| row_of(&cases[0], name).and_then(|i| convex[i].as_ref().ok());
    let chosen = offsets(convex_row("(paper-convex-limited)"), 3);
    let euler_wide = [offsets(convex_row("as paper-convex)"), 2), offsets(convex_row("as paper-convex)"), 3)];
    let euler =
        [offsets(convex_row("(paper-convex-euler)"), 2), offsets(convex_row("(paper-convex-euler)"), 3)];
    let latency = offsets(convex[6].as_ref().ok(), 3);
    let _ = write!(
        out,
        "# Where the paper's formation-error peaks come from\n\n\
         Generated by `cargo run --release -p swath-plot --example peaks_table > docs/peaks.md`.\n\n\
         The paper (section 4) reports two peaks of the angle error per lap of the ellipse, \"where the \
         curvature of the ellipse is the highest\", and peaks at \"the non-convex parts\" of the sine. With \
         ideal information and exact integration a formation at its equilibrium stays there exactly \
         (DESIGN.md §2: every robot turns about the same instantaneous centre), so after the initial offsets \
         have decayed the error is zero whatever the leader does: the built-ins `paper-convex` and \
         `paper-nonconvex` stay below {ideal} rad (the ideal rows below). The peaks must come from something the ideal cases leave out: a limitation of the robots, or the way the paper's simulations moved them. The tables below run \
         each case with one candidate switched on at a time and place every follower's peaks on the wall \
         with `swath_plot::peaks` (the point of the wall nearest to the leader at the time of the peak):\n\n\
         - **ellipse**: laps of the leader's ellipse parameter, each starting at a point of lowest curvature \
         (top or bottom), two whole laps after the settling time; a lap's peaks are its two largest maxima a \
         quarter lap apart, given as the signed offset from the nearest end (x = ±20, parameter 0 or π), \
         positive past it in the direction of travel;\n\
         - **sine**: periods 20π of x starting at x = 20π k, two whole ones after the settling time; a \
         period's peak is its largest value, given by its x and the part of the wall it is on.\n\n\
         ## Which parts of the sine are non-convex\n\n\
         The robots are below the wall y = 5 + 4 sin(0.1 x), with the followers on the side away from it. \
         The paper calls the ellipse, seen from outside, convex: the wall bulges toward the robots and the \
         centre of its curvature is on the far side of the wall. On the sine, y'' = −0.04 sin(0.1 x). Where \
         y'' > 0 (the troughs, sin(0.1 x) < 0) the wall bends up, its centre of curvature is above it, on the \
         far side from the robots: it bulges toward them, **convex** as on the ellipse. Where y'' < 0 (the \
         crests, sin(0.1 x) > 0) the centre of curvature is below the wall, on the robots' side: they are \
         inside the bend, and the wall is **non-convex** (concave toward them). The region above the wall \
         (the obstacle) is convex exactly where y'' ≥ 0, which says the same. So the paper's peaks \"at the \
         non-convex parts\" are at the crests, where the leader's path (the wall offset by d_w = 8 toward \
         the robots) has its smallest radius, 25 − 8 = 17; at the troughs it is 25 + 8 = 33. In both of the \
         paper's cases the peaks it reports are where the leader's path curves most.\n\n",
        ideal = f(ideal_max),
    );
    for (case, results) in cases.iter().zip(&results) {
        table(&mut out, case, results);
    }
    let _ = write!(
        out,
        "## What the tables show\n\n\
         - **No error at all** from the leader's sensing (noise, resolution), from holding the relative \
         measurements between samples, or from a longer control period: the followers track whatever the \
         leader does, and in a steady turn every relative measurement of a formation at its equilibrium is \
         constant, so a held or late sample of it is still exact. The errors stay at rounding level.\n\
         - **Message latency** and **wheel acceleration limits** act only while the leader's commands \
         change: the followers apply ω₁ and v₁ late or slowly. Their errors grow with the rate of change of \
         the curvature, which is largest on the approach to each end of the ellipse, not at it (the peaks \
         of R3 with a latency of 10 periods sit {lat0}° to {lat1}° from the ends), and with every jump of the leader's ω (at its refits and frame \
         switches); on the sine their peaks fall near the troughs.\n\
         - **Relative-sensing noise** gives errors everywhere, of the order of the noise; their largest \
         values do not keep to the ends or to one kind of part of the sine.\n\
         - **A top wheel speed** is the one limitation that puts the peaks at the ends of the ellipse, two \
         per lap, for both angle errors. In a steady turn of radius R (the leader's path) follower i must \
         run at v₁(1 + (i − 1)L/R) and its outer wheel ω₁b/2 faster still: on the ellipse the outer follower \
         R3 needs {n3} at the ends (R = 10) and {n3f} at the top and bottom (R = 45). With a top speed just \
         below the need at the ends, it falls behind only there and catches up as the turn eases: its peaks \
         sit {ch0}° to {ch1}° from the ends (paper-convex-limited). Clipping each wheel alone (`per_wheel`) turns the robot off the arc it \
         asked for and breaks the formation; scaling both wheels together (`keep_curvature`) keeps it.\n\
         - The limit cannot put **both followers'** peaks at the ends. R2 needs at most {n2} (R = 10); \
         for R3 to be held back no farther than 20° from an end the top speed must stay above its need \
         there, {n3_20}. A top speed below {n2} (the row with 1.7) holds R2 back too, and then R3 is \
         saturated over a long arc and its peaks move well past the ends. In paper-convex-limited R2 is \
         never limited and stays in formation to rounding error.\n\
         - On the **sine**, the same limitation puts the peaks on the **convex** parts (the troughs), not \
         on the non-convex parts the paper names. There the followers are outside the turn (R3 needs \
         v₁(1 + 12/33) = 1.36 v₁), while at the crests they are inside it and slower than the leader \
         (R3 at v₁(1 − 12/17) = 0.29 v₁): no top speed can act at a crest. With the convex case's top \
         speed (2.15) nothing saturates on the sine at all; paper-nonconvex-limited uses 1.3.\n\n\
         ## Euler steps put both cases' peaks where the paper has them\n\n\
         Both of the paper's statements fit an error that grows with the curvature of the leader's path \
         whichever side of the turn the followers are on. A first-order (Euler) motion update, which a \
         simulation of the time would plausibly have used, is one: each step moves a robot along the \
         heading it had at the start of the period, about v ω dt²/2 outside the arc it would drive, so the \
         formation does not turn rigidly and the law settles at an offset that grows with the turn rate. \
         The table below is computed with the follower law of `swath-core` and exact measurements, in a \
         steady turn; the errors double with dt:\n\n",
        n3 = f(convex_need(0.0, 3)),
        n3f = f(convex_need(FRAC_PI_2, 3)),
        n2 = f(convex_need(0.0, 2)),
        n3_20 = f(convex_need(20_f64.to_radians(), 3)),
        lat0 = f(latency.0),
        lat1 = f(latency.1),
        ch0 = f(chosen.0),
        ch1 = f(chosen.1),
    );
    euler_table(&mut out);
    let _ = write!(
        out,
        "In a steady turn the Euler errors are largest at the ends of the ellipse and, on the sine, larger \
         at the crests (non-convex, radius 17) than at the troughs (radius 33): both of the paper's shapes \
         at once. The simulator offers the same step as `integration = \"euler\"` (DESIGN.md §2 keeps exact \
         arcs as the model of a robot; Euler steps are for reproducing simulations that used them), and the \
         Euler rows of the tables above run it in the loop, with the leader's own servo:\n\n\
         - On the **sine** every peak of both followers falls on a non-convex part, as the paper says.\n\
         - On the **ellipse**, with paper-convex's wall sensor range of 12, R2's peaks sit {w20}° to {w21}° \
         past the ends but R3's {w30}° to {w31}°: some 25° past each end the leader's fit, and with it its \
         turn rate, jumps several times (from 0.14 to −0.007 within a second). Exact arcs do not mind \
         (the followers take ω₁ from the message), but each jump disturbs an Euler-stepped formation and \
         adds a second bump past the end. With a range of 8 (still above d_w √2 ≈ 7.1; the leader's wall \
         error is smaller too) the jumps are mostly gone and the peaks of both followers sit {e20}° to \
         {e31}° from the ends (positive past them), two per lap.\n\n\
         ## The configuration shipped\n\n\
         `swath reproduce` runs `paper-convex-euler` and `paper-nonconvex-euler`: the ideal cases with \
         `integration = \"euler\"`, and on the ellipse a wall sensor range of 8. Their scenario files give \
         the reasons, the report places every peak from the run's own data, and its error figures draw the \
         steady part on its own scale. `paper-convex-limited` and `paper-nonconvex-limited` keep the best \
         that a limitation of the robots can do: peaks at the ends {ch0}° to {ch1}° past them for the outer \
         follower only, and on the wrong parts of the sine.\n",
        w20 = f(euler_wide[0].0),
        w21 = f(euler_wide[0].1),
        w30 = f(euler_wide[1].0),
        w31 = f(euler_wide[1].1),
        e20 = f(euler[0].0.min(euler[1].0)),
        e31 = f(euler[0].1.max(euler[1].1)),
        ch0 = f(chosen.0),
        ch1 = f(chosen.1),
    );
    print!("{out}");
}
