//! The sensing, communication and odometry models: each noise model's statistics against its
//! parameters, the geometry of ray casts, latency and loss, the independence of random
//! streams, the ring-derived relative sensing of a Khepera-like ring, odometry drift, and the
//! `[sensing]` keys of a scenario.
//!
//! Sampling bounds: a mean of N draws of σ is checked within 5σ/√N; a sample standard
//! deviation within a relative 5/√(2N) (its standard error for a normal sample, ≈ 1/√(2N));
//! a rate p within 5·√(p(1−p)/N). With the fixed seeds here the tests are deterministic; the
//! bounds say why they would also pass for other seeds (with probability ≈ 1 − 6e-7 each).

use core::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use swath_core::follower::{Command, PredecessorMessage};
use swath_core::math::{Pose, Vec2, arc_step, wrap_angle};
use swath_sim::rng::{Device, stream};
use swath_sim::scenario::{LeaderMode, Scenario, ScenarioError, load_text};
use swath_sim::sensing::range::{KHEPERA_RADIUS, ray_disc};
use swath_sim::sensing::{
    Link, LinkParams, Mount, Odometry, OdometryParams, Preset, RangeFinder, RangeParams, RangeRing,
    RangeSensor, RangeSpec, RayWorld, RelativeDevice, RelativeMode, RelativeParams, RelativeSensor,
    RelativeTarget, Response, alpha_from_bearing, relative_error, true_alpha,
};
use swath_sim::wall::{Wall, WallShape};

// ---------------------------------------------------------------------------------------------
// Helpers

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Checks a sample of N draws of a distribution of mean `mean` and standard deviation `sigma`.
#[track_caller]
fn assert_normal_sample(xs: &[f64], mean: f64, sigma: f64) {
    let n = xs.len() as f64;
    let (m, s) = mean_std(xs);
    assert!(
        (m - mean).abs() <= 5.0 * sigma / n.sqrt(),
        "mean {m}, expected {mean} ± {}",
        5.0 * sigma / n.sqrt()
    );
    let rel = 5.0 / (2.0 * n).sqrt();
    assert!((s / sigma - 1.0).abs() <= rel, "std {s}, expected {sigma} (± {:.1} %)", 100.0 * rel);
}

#[track_caller]
fn assert_rate(hits: usize, n: usize, p: f64) {
    let rate = hits as f64 / n as f64;
    let bound = 5.0 * (p * (1.0 - p) / n as f64).sqrt();
    assert!((rate - p).abs() <= bound, "rate {rate}, expected {p} ± {bound}");
}

fn linear(min_range: f64, max_range: f64) -> RangeParams {
    RangeParams { min_range, ..RangeParams::ideal(max_range) }
}

fn no_bodies() -> RayWorld<'static> {
    RayWorld { wall: None, bodies: &[], skip: None }
}

/// A straight wall along y = `y`.
fn horizontal_wall(y: f64) -> Wall {
    Wall::new(&WallShape::Polyline { points: vec![Vec2::new(-100.0, y), Vec2::new(100.0, y)], closed: false })
        .unwrap()
}

// ---------------------------------------------------------------------------------------------
// Random streams

#[test]
fn the_same_seed_gives_the_same_stream_twice() {
    let draw = |seed, robot, device| {
        let mut r = stream(seed, robot, device);
        (0..100).map(|_| r.next_u64()).collect::<Vec<_>>()
    };
    assert_eq!(draw(42, 3, Device::Range(2)), draw(42, 3, Device::Range(2)));
    assert_ne!(draw(42, 3, Device::Range(2)), draw(43, 3, Device::Range(2)), "seed");
    assert_ne!(draw(42, 3, Device::Range(2)), draw(42, 4, Device::Range(2)), "robot");
    assert_ne!(draw(42, 3, Device::Range(2)), draw(42, 3, Device::Range(3)), "device");
    assert_ne!(draw(42, 3, Device::Odometry), draw(42, 3, Device::LinkToFollower), "device");
}

#[test]
fn a_stream_is_a_fixed_sequence() {
    // The first word of one stream, pinned: the key derivation, the stream numbering and the
    // ChaCha8 of rand_chacha are part of the output format (crate::rng docs). If this
    // changes, every noisy run changes.
    let mut r = stream(0, 1, Device::Range(0));
    let first = r.next_u64();
    let mut again = stream(0, 1, Device::Range(0));
    assert_eq!(again.next_u64(), first);
    assert_eq!(first, PINNED_FIRST_WORD, "stream(0, 1, Range(0)) changed: {first:#018x}");
}

/// `stream(0, 1, Device::Range(0)).next_u64()`.
const PINNED_FIRST_WORD: u64 = 0xe646_6e02_af08_4dc7;

#[test]
fn standard_normal_and_uniform_draws_have_their_moments() {
    let mut r = stream(5, 1, Device::Odometry);
    let n = 40_000;
    let z: Vec<f64> = (0..n).map(|_| r.normal()).collect();
    assert_normal_sample(&z, 0.0, 1.0);
    let u: Vec<f64> = (0..n).map(|_| r.uniform()).collect();
    // Uniform [0, 1): mean 1/2, σ = 1/√12 (its std estimator's error is smaller than a
    // normal's, so the normal bound holds).
    assert_normal_sample(&u, 0.5, (1.0f64 / 12.0).sqrt());
}

#[test]
fn adding_a_sensor_leaves_the_other_sensors_draws_unchanged() {
    let params = RangeParams {
        noise_abs: 0.05,
        dropout: 0.1,
        outlier: 0.05,
        detect_robots: true,
        ..linear(0.0, 10.0)
    };
    let two = RangeSpec { mounts: vec![Mount::at_centre(0.0), Mount::at_centre(FRAC_PI_2)], params };
    let mut three = two.clone();
    three.mounts.push(Mount::at_centre(PI));
    let mut ring2 = RangeRing::new(&two, 9, 2);
    let mut ring3 = RangeRing::new(&three, 9, 2);
    let wall = horizontal_wall(3.0);
    let bodies = [(Vec2::new(0.0, 0.0), 0.1), (Vec2::new(4.0, 0.0), 0.5), (Vec2::new(-2.0, 0.0), 0.5)];
    let world = RayWorld { wall: Some(&wall), bodies: &bodies, skip: Some(0) };
    let mut seen_returns = 0;
    for k in 0..500 {
        let pose = Pose::new(0.0, 0.0, 0.001 * k as f64);
        let a = ring2.measure(&world, pose).to_vec();
        let b = ring3.measure(&world, pose).to_vec();
        assert_eq!(a[..], b[..2], "period {k}");
        seen_returns += a.iter().flatten().count();
    }
    assert!(seen_returns > 500, "the sensors did return ({seen_returns})");
}

// ---------------------------------------------------------------------------------------------
// Range sensor: noise models

#[test]
fn gaussian_noise_has_sigma_abs_plus_rel_times_range() {
    let params = RangeParams { noise_abs: 0.01, noise_rel: 0.02, ..linear(0.0, 100.0) };
    let sensor = RangeFinder::new(Mount::at_centre(0.0), params);
    let mut rng = stream(1, 1, Device::Range(0));
    for t in [0.5, 2.0, 10.0] {
        let sigma = 0.01 + 0.02 * t;
        let errors: Vec<f64> = (0..20_000).map(|_| sensor.reading(t, &mut rng).unwrap() - t).collect();
        assert_normal_sample(&errors, 0.0, sigma);
    }
}

#[test]
fn dropout_loses_returns_at_its_rate() {
    let params = RangeParams { dropout: 0.2, ..linear(0.0, 10.0) };
    let sensor = RangeFinder::new(Mount::at_centre(0.0), params);
    let mut rng = stream(2, 1, Device::Range(0));
    let n = 20_000;
    let lost = (0..n).filter(|_| sensor.reading(3.0, &mut rng).is_none()).count();
    assert_rate(lost, n, 0.2);
}

#[test]
fn outliers_replace_returns_at_their_rate_uniformly_over_the_range() {
    // Dropout first, then outliers among the returns that are not dropped (the Robotarium's
    // order): P(outlier) = (1 − 0.1)·0.3 overall, 0.3 among the returns.
    let params = RangeParams { dropout: 0.1, outlier: 0.3, ..linear(0.5, 4.5) };
    let sensor = RangeFinder::new(Mount::at_centre(0.0), params);
    let mut rng = stream(3, 1, Device::Range(0));
    let n = 20_000;
    let readings: Vec<Option<f64>> = (0..n).map(|_| sensor.reading(2.0, &mut rng)).collect();
    let returned: Vec<f64> = readings.iter().flatten().copied().collect();
    assert_rate(n - returned.len(), n, 0.1);
    let outliers: Vec<f64> = returned.iter().copied().filter(|&r| r != 2.0).collect();
    assert_rate(outliers.len(), returned.len(), 0.3);
    assert!(outliers.iter().all(|r| (0.5..=4.5).contains(r)));
    // Uniform on [0.5, 4.5]: mean 2.5, σ = 4/√12.
    assert_normal_sample(&outliers, 2.5, 4.0 / 12f64.sqrt());
}

#[test]
fn quantisation_rounds_to_the_step_with_uniform_error() {
    let res = 0.01;
    let params = RangeParams { resolution: res, ..linear(0.0, 10.0) };
    let sensor = RangeFinder::new(Mount::at_centre(0.0), params);
    let mut rng = stream(4, 1, Device::Range(0));
    let mut truth = stream(4, 1, Device::Range(1));
    let errors: Vec<f64> = (0..20_000)
        .map(|_| {
            let t = truth.uniform_in(0.2, 0.8);
            let r = sensor.reading(t, &mut rng).unwrap();
            let steps = r / res;
            assert!((steps - steps.round()).abs() < 1e-9, "{r} is not a multiple of {res}");
            assert!((r - t).abs() <= 0.5 * res + 1e-12);
            r - t
        })
        .collect();
    // Rounding error of a t spread over many steps: uniform on [−res/2, res/2].
    assert_normal_sample(&errors, 0.0, res / 12f64.sqrt());
}

#[test]
fn readings_are_clamped_to_the_range_and_the_blind_zone_returns_nothing() {
    let params = RangeParams { noise_abs: 1.0, ..linear(1.0, 2.0) };
    let sensor = RangeFinder::new(Mount::at_centre(0.0), params);
    let mut rng = stream(6, 1, Device::Range(0));
    for _ in 0..1000 {
        let r = sensor.reading(1.5, &mut rng).unwrap();
        assert!((1.0..=2.0).contains(&r));
    }
    assert_eq!(sensor.reading(0.99, &mut rng), None);
}

#[test]
fn khepera_ir_inverts_its_reading_and_its_error_grows_with_the_cube_of_distance() {
    let d0 = 0.01;
    let exact = RangeParams { response: Response::KheperaIr, ..linear(d0, 0.05) };
    let sensor = RangeFinder::new(Mount::at_centre(0.0), exact);
    let mut rng = stream(7, 1, Device::Range(0));
    for t in [0.012, 0.02, 0.035, 0.049] {
        let r = sensor.reading(t, &mut rng).unwrap();
        assert!((r - t).abs() < 1e-15, "{r} vs {t}");
    }
    // Saturated below d0; nothing beyond the range.
    assert_eq!(sensor.reading(0.004, &mut rng), Some(d0));
    assert_eq!(sensor.true_distance(&no_bodies(), Pose::default()), None);

    // Reading noise σ = 0.01 of full scale: distance σ ≈ σ t³ / (2 d0²) by the delta method,
    // 1.69e-4 at 1.5 cm and 1.35e-3 at 3 cm (8×). Checked within 10 %: sampling 2.5 %, plus
    // the delta method's neglected terms, O((σ/r)²) ≈ 1 % at 3 cm where σ/r = 9 %.
    let noisy = RangeFinder::new(Mount::at_centre(0.0), RangeParams { noise_abs: 0.01, ..exact });
    let mut spread = Vec::new();
    for t in [0.015, 0.03] {
        let errors: Vec<f64> =
            (0..20_000).filter_map(|_| noisy.reading(t, &mut rng)).map(|r| r - t).collect();
        assert!(errors.len() > 19_900, "below threshold: {}", 20_000 - errors.len());
        let (_, s) = mean_std(&errors);
        let predicted = 0.01 * t.powi(3) / (2.0 * d0 * d0);
        assert!((s / predicted - 1.0).abs() < 0.10, "t = {t}: σ {s}, predicted {predicted}");
        spread.push(s);
    }
    assert!(spread[1] / spread[0] > 7.0, "{spread:?}");
}

#[test]
fn khepera_ir_readings_below_the_threshold_are_no_return() {
    // At 4.9 cm the reading (1/4.9)² = 0.04165 is 0.0016 above the threshold 0.04 of 5 cm;
    // with σ = 0.01, P(below) = Φ(−0.165) = 0.434.
    let params = RangeParams { response: Response::KheperaIr, noise_abs: 0.01, ..linear(0.01, 0.05) };
    let sensor = RangeFinder::new(Mount::at_centre(0.0), params);
    let mut rng = stream(8, 1, Device::Range(0));
    let n = 20_000;
    let lost = (0..n).filter(|_| sensor.reading(0.049, &mut rng).is_none()).count();
    let z = ((0.01f64 / 0.049).powi(2) - 0.04) / 0.01;
    assert_rate(lost, n, normal_cdf(-z));
}

/// Φ by the Abramowitz–Stegun 7.1.26 erf approximation (|error| < 1.5e-7).
fn normal_cdf(x: f64) -> f64 {
    let z = x.abs() / 2f64.sqrt();
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    if x >= 0.0 { 0.5 * (1.0 + erf) } else { 0.5 * (1.0 - erf) }
}

// ---------------------------------------------------------------------------------------------
// Range sensor: geometry

#[test]
fn a_ray_sees_a_disc_at_the_closed_form_distance() {
    let o = Vec2::new(0.0, 0.0);
    let x = Vec2::new(1.0, 0.0);
    // Centre at (D, h), radius R: t = D − √(R² − h²).
    for (d, h, r) in [(5.0, 0.0, 1.0), (5.0, 0.6, 1.0), (3.0, -0.999, 1.0), (0.2, 0.05, 0.1)] {
        let t = ray_disc(o, x, Vec2::new(d, h), r).unwrap();
        let expected = d - (r * r - h * h).sqrt();
        assert!((t - expected).abs() < 1e-14, "{t} vs {expected}");
    }
    assert_eq!(ray_disc(o, x, Vec2::new(5.0, 1.5), 1.0), None, "passes beside");
    assert_eq!(ray_disc(o, x, Vec2::new(-5.0, 0.0), 1.0), None, "behind");
    assert_eq!(ray_disc(o, x, Vec2::new(0.3, 0.0), 1.0), Some(0.0), "from inside");

    // Through a sensor: a robot at the world origin heading +y sees a disc 3 ahead; its own
    // body (skip) is not seen, one beyond max_range is not seen.
    let bodies = [(Vec2::new(0.0, 0.0), 0.5), (Vec2::new(0.2, 3.0), 0.5), (Vec2::new(0.0, 20.0), 0.5)];
    let world = RayWorld { wall: None, bodies: &bodies, skip: Some(0) };
    let sensor =
        RangeFinder::new(Mount::at_centre(0.0), RangeParams { detect_robots: true, ..linear(0.0, 10.0) });
    let mut rng = stream(0, 1, Device::Range(0));
    let got = sensor.measure(&world, Pose::new(0.0, 0.0, FRAC_PI_2), &mut rng).unwrap();
    assert!((got.range - (3.0 - (0.25f64 - 0.04).sqrt())).abs() < 1e-14);
    assert_eq!(got.mount_angle, 0.0);
    // Turned away from it: the far disc is beyond max_range.
    let away = RayWorld { bodies: &bodies[..1], ..world };
    assert_eq!(sensor.measure(&away, Pose::new(0.0, 0.0, FRAC_PI_2), &mut rng), None);
    // Without detect_robots, bodies are invisible.
    let blind = RangeFinder::new(Mount::at_centre(0.0), linear(0.0, 10.0));
    assert_eq!(blind.measure(&world, Pose::new(0.0, 0.0, FRAC_PI_2), &mut rng), None);
}

#[test]
fn the_aperture_returns_the_nearest_of_its_rays() {
    // Rays at −15°, 0°, +15°. The wall y = 1 straight ahead of a robot heading +y (1 away on
    // the axis). A small disc on the +15° ray at 0.5: only that ray hits it (the axis passes
    // 0.5·sin 15° = 0.129 from its centre, more than its radius 0.05).
    let wall = horizontal_wall(1.0);
    let c = Vec2::from_angle(FRAC_PI_2 + 15f64.to_radians()) * 0.5;
    let bodies = [(c, 0.05)];
    let world = RayWorld { wall: Some(&wall), bodies: &bodies, skip: None };
    let cone = RangeParams { aperture: 30f64.to_radians(), rays: 3, detect_robots: true, ..linear(0.0, 5.0) };
    let mut rng = stream(0, 1, Device::Range(0));
    let pose = Pose::new(0.0, 0.0, FRAC_PI_2);
    let got = RangeFinder::new(Mount::at_centre(0.0), cone).measure(&world, pose, &mut rng).unwrap();
    assert!((got.range - 0.45).abs() < 1e-12, "{}", got.range);
    // One ray: the wall.
    let one = RangeParams { aperture: 0.0, rays: 1, ..cone };
    let got = RangeFinder::new(Mount::at_centre(0.0), one).measure(&world, pose, &mut rng).unwrap();
    assert!((got.range - 1.0).abs() < 1e-12);
    // Without the disc the nearest ray is the central one (the edges reach the wall at
    // 1/cos 15°).
    let bare = RayWorld { bodies: &[], ..world };
    let got = RangeFinder::new(Mount::at_centre(0.0), cone).measure(&bare, pose, &mut rng).unwrap();
    assert!((got.range - 1.0).abs() < 1e-12);
}

#[test]
fn returns_are_measured_from_the_body_centre_along_the_mount() {
    // A sensor 0.1 forward and 0.05 left of the centre, pointing forward, 2 from a wall ahead:
    // the sensor reads 1.9, the return is 1.9 + 0.1 along the mount direction.
    let wall = Wall::new(&WallShape::Polyline {
        points: vec![Vec2::new(2.0, -10.0), Vec2::new(2.0, 10.0)],
        closed: false,
    })
    .unwrap();
    let world = RayWorld { wall: Some(&wall), bodies: &[], skip: None };
    let mount = Mount { angle: 0.0, position: Vec2::new(0.1, 0.05) };
    let sensor = RangeFinder::new(mount, linear(0.0, 5.0));
    let mut rng = stream(0, 1, Device::Range(0));
    assert!((sensor.true_distance(&world, Pose::default()).unwrap() - 1.9).abs() < 1e-14);
    assert!((sensor.measure(&world, Pose::default(), &mut rng).unwrap().range - 2.0).abs() < 1e-14);
    // On the rim of a body of radius 0.5 at 45°: the reported range is the hit's distance from
    // the centre along that direction.
    let rim = RangeFinder::new(Mount::on_rim(FRAC_PI_4, 0.5), linear(0.0, 5.0));
    let got = rim.measure(&world, Pose::default(), &mut rng).unwrap();
    assert!((got.range - 2.0 * 2f64.sqrt()).abs() < 1e-12, "{}", got.range);
}

#[test]
fn the_ideal_sensor_is_todays_sensor_bit_for_bit() {
    let wall =
        Wall::new(&WallShape::Ellipse { center: Vec2::new(0.0, 15.0), semi_axes: Vec2::new(20.0, 10.0) })
            .unwrap();
    let ideal = Preset::Ideal.range(1.0, 15.0);
    let mut ring = RangeRing::new(&ideal, 0, 1);
    let bodies = [(Vec2::new(0.0, 0.0), 0.5), (Vec2::new(0.0, -2.0), 0.5)];
    let world = RayWorld { wall: Some(&wall), bodies: &bodies, skip: Some(0) };
    let mut poses = stream(11, 1, Device::Odometry);
    let mut seen = 0;
    for _ in 0..2000 {
        let pose =
            Pose::new(poses.uniform_in(-25.0, 25.0), poses.uniform_in(-5.0, 35.0), poses.uniform_in(-PI, PI));
        let new: Vec<_> = ring.measure(&world, pose).to_vec();
        for (mount, got) in ideal.mounts.iter().zip(&new) {
            let old = RangeSensor { mount_angle: mount.angle, max_range: 15.0 }.measure(&wall, pose);
            assert_eq!(got.map(|r| r.range.to_bits()), old.map(|r| r.range.to_bits()));
            assert_eq!(got.map(|r| r.mount_angle), old.map(|r| r.mount_angle));
            seen += usize::from(old.is_some());
        }
    }
    assert!(seen > 1000);
}

/// A ring's rays are its body-frame rays turned by the heading: each reading of an ideal ring is
/// the nearest of `RayWorld::cast_toward` from `p + R(h)·m` along `R(h)·u` for each ray `u` of
/// the mount (`h = from_angle(φ)`, `R(h)·u = (h_x u_x − h_y u_y, h_y u_x + h_x u_y)`, `u` the
/// unit vector of the mount angle, or of the angle plus the ray's offset in a cone), plus the
/// mount position's component along the mount, bit for bit; so are `RangeFinder::measure` and
/// `true_distance` of each sensor alone. Rings centred (a wall patch and discs seen from the
/// centre) and off-centre (a cast per ray), of one ray and of cones, among a wall and bodies.
#[test]
fn ring_readings_are_casts_along_the_turned_body_rays_bit_for_bit() {
    let wall = Wall::new(&WallShape::Polyline {
        points: vec![Vec2::new(-9.0, -3.0), Vec2::new(2.0, 6.5), Vec2::new(9.0, -1.0), Vec2::new(0.0, -9.0)],
        closed: true,
    })
    .unwrap();
    let mut draws = stream(21, 1, Device::Odometry);
    let mut bodies: Vec<(Vec2, f64)> = (0..12)
        .map(|_| {
            (Vec2::new(draws.uniform_in(-6.0, 6.0), draws.uniform_in(-6.0, 6.0)), draws.uniform_in(0.1, 1.0))
        })
        .collect();
    let ideal = RangeParams { detect_robots: true, ..RangeParams::ideal(6.0) };
    let cone = RangeParams { aperture: 0.5, rays: 3, ..ideal };
    let centred: Vec<Mount> = [0.0, 1.0, -2.5, PI, 7.0].map(Mount::at_centre).to_vec();
    let placed = vec![
        Mount { angle: 0.3, position: Vec2::new(0.2, -0.1) },
        Mount::at_centre(-1.2),
        Mount::on_rim(2.0, 0.4),
        Mount { angle: -7.5, position: Vec2::new(-0.05, 0.3) },
    ];
    let specs = [(&centred, ideal), (&centred, cone), (&placed, ideal), (&placed, cone)];
    let mut rings: Vec<RangeRing> = specs
        .iter()
        .map(|(mounts, params)| RangeRing::new(&RangeSpec { mounts: mounts.to_vec(), params: *params }, 0, 1))
        .collect();
    let mut hits = 0;
    for _ in 0..500 {
        let pose =
            Pose::new(draws.uniform_in(-5.0, 5.0), draws.uniform_in(-5.0, 5.0), draws.uniform_in(-9.0, 9.0));
        // The robot's own body, skipped.
        bodies[0] = (pose.position(), 0.45);
        let world = RayWorld { wall: Some(&wall), bodies: &bodies, skip: Some(0) };
        let h = Vec2::from_angle(pose.phi);
        let turned = |u: Vec2| Vec2::new(h.x * u.x - h.y * u.y, h.y * u.x + h.x * u.y);
        for (ring, (mounts, params)) in rings.iter_mut().zip(&specs) {
            let readings = ring.measure(&world, pose).to_vec();
            for (k, (m, reading)) in mounts.iter().zip(&readings).enumerate() {
                let origin = if m.position == Vec2::ZERO {
                    pose.position()
                } else {
                    pose.position() + turned(m.position)
                };
                let cast = |u: Vec2| world.cast_toward(origin, turned(u), params.max_range, true);
                let t = if params.rays == 1 {
                    cast(Vec2::from_angle(m.angle))
                } else {
                    let step = params.aperture / f64::from(params.rays - 1);
                    (0..params.rays)
                        .filter_map(|j| {
                            cast(Vec2::from_angle(m.angle + (-0.5 * params.aperture + step * f64::from(j))))
                        })
                        .min_by(f64::total_cmp)
                };
                let along = m.position.dot(Vec2::from_angle(m.angle));
                let expected = t.map(|t| if along == 0.0 { t } else { t + along });
                let bits = |r: Option<f64>| r.map(f64::to_bits);
                assert_eq!(bits(reading.map(|r| r.range)), bits(expected), "mount {k} at {pose:?}");
                let sensor = RangeFinder::new(*m, *params);
                assert_eq!(bits(sensor.true_distance(&world, pose)), bits(t), "mount {k} at {pose:?}");
                let mut rng = stream(0, 1, Device::Range(0));
                let alone = sensor.measure(&world, pose, &mut rng);
                assert_eq!(bits(alone.map(|r| r.range)), bits(expected), "mount {k} at {pose:?}");
                hits += usize::from(t.is_some());
            }
        }
    }
    // 500 poses × 18 mounts = 9000 readings; the wall is within 6 of most poses in most
    // directions, so most are hits (not a test of nothing).
    assert!(hits > 5000, "{hits}");
}

// ---------------------------------------------------------------------------------------------
// Presets

#[test]
fn presets_have_their_published_values() {
    let ideal = Preset::Ideal.range(-1.0, 6.0);
    assert_eq!(ideal.mounts.iter().map(|m| m.angle).collect::<Vec<_>>(), [0.0, -FRAC_PI_4, -FRAC_PI_2]);
    assert_eq!(ideal.params, RangeParams::ideal(6.0));

    let k = Preset::Khepera.range(1.0, 6.0);
    assert_eq!(k.mounts.len(), 6);
    for m in &k.mounts {
        assert!((m.position.norm() - KHEPERA_RADIUS).abs() < 1e-15);
    }
    assert_eq!(
        (k.params.min_range, k.params.max_range, k.params.response),
        (0.01, 0.05, Response::KheperaIr)
    );

    let r = Preset::Robotarium.range(1.0, 6.0);
    assert_eq!(r.mounts.len(), 7);
    assert_eq!(
        (r.params.max_range, r.params.noise_rel, r.params.dropout, r.params.outlier),
        (1.2, 0.03, 0.035, 0.014)
    );

    let l = Preset::Lidar.range(1.0, 6.0);
    assert_eq!(l.mounts.len(), 360);
    assert!((wrap_angle(l.mounts[1].angle - l.mounts[0].angle) - 1f64.to_radians()).abs() < 1e-15);
    assert_eq!((l.params.min_range, l.params.max_range, l.params.noise_abs), (0.15, 12.0, 0.01));
}

#[test]
fn the_robotarium_preset_reproduces_its_noise_model() {
    // 3 % proportional noise on valid readings, 3.5 % dropout, then 1.4 % outliers.
    let spec = Preset::Robotarium.range(1.0, 0.0);
    let sensor = RangeFinder::new(spec.mounts[3], spec.params);
    let mut rng = stream(12, 1, Device::Range(3));
    let n = 40_000;
    let t = 0.8;
    let readings: Vec<Option<f64>> = (0..n).map(|_| sensor.reading(t, &mut rng)).collect();
    let returned: Vec<f64> = readings.iter().flatten().copied().collect();
    assert_rate(n - returned.len(), n, 0.035);
    // Outliers: uniform on [0, 1.2]; a Gaussian reading is within 6σ = 0.144 of 0.8, so count
    // those farther as outliers and correct for the outliers that land inside that band.
    let far = returned.iter().filter(|&&r| (r - t).abs() > 0.144).count();
    let p_far = 0.014 * (1.0 - 2.0 * 0.144 / 1.2);
    assert_rate(far, returned.len(), p_far);
    let near: Vec<f64> = returned.iter().copied().filter(|r| (r - t).abs() <= 0.144).collect();
    // The band holds the Gaussian readings and ~0.34 % of outliers (0.014·0.24): the mean is
    // still 0.8 within the bound; the std is checked loosely (outliers in the band widen it by
    // < 1 %).
    let (m, s) = mean_std(&near);
    assert!((m - t).abs() < 5.0 * 0.024 / (near.len() as f64).sqrt() + 1e-4, "{m}");
    assert!((s / 0.024 - 1.0).abs() < 0.03, "{s}");
}

// ---------------------------------------------------------------------------------------------
// Relative sensing

#[test]
fn the_ideal_relative_device_is_todays_sensor_bit_for_bit() {
    let mut dev = RelativeDevice::new(RelativeParams::IDEAL);
    let mut rng = stream(0, 2, Device::RelativeToPredecessor);
    let before = rng.clone();
    let mut poses = stream(13, 1, Device::Odometry);
    for k in 0..1000 {
        let me =
            Pose::new(poses.uniform_in(-5.0, 5.0), poses.uniform_in(-5.0, 5.0), poses.uniform_in(-PI, PI));
        let pred =
            Pose::new(poses.uniform_in(-5.0, 5.0), poses.uniform_in(-5.0, 5.0), poses.uniform_in(-PI, PI));
        let target = RelativeTarget { position: pred.position(), radius: 0.5, expected_bearing: FRAC_PI_2 };
        let got = dev.measure(0.01 * k as f64, me, &target, None, &mut rng).unwrap();
        let old = RelativeSensor.measure(me, pred).unwrap();
        assert_eq!(
            (got.range.to_bits(), got.bearing.to_bits()),
            (old.range.to_bits(), old.bearing.to_bits())
        );
    }
    assert_eq!(rng, before, "the ideal sensor draws nothing");
}

#[test]
fn range_and_bearing_noise_have_their_sigmas_and_limits_apply() {
    let params = RelativeParams {
        range_noise: 0.05,
        bearing_noise: 0.02,
        max_range: 4.0,
        fov: PI,
        ..RelativeParams::IDEAL
    };
    let mut dev = RelativeDevice::new(params);
    let mut rng = stream(14, 2, Device::RelativeToPredecessor);
    let me = Pose::new(1.0, 1.0, 0.3);
    let target = RelativeTarget { position: Vec2::new(1.0, 3.0), radius: 0.5, expected_bearing: FRAC_PI_2 };
    let (mut dr, mut db) = (Vec::new(), Vec::new());
    for k in 0..20_000 {
        let m = dev.measure(k as f64, me, &target, None, &mut rng).unwrap();
        let e = relative_error(m, me, target.position);
        dr.push(e.range);
        db.push(e.bearing);
    }
    assert_normal_sample(&dr, 0.0, 0.05);
    assert_normal_sample(&db, 0.0, 0.02);
    // Beyond max_range, and behind (outside a field of view of π centred on the heading).
    let far = RelativeTarget { position: Vec2::new(1.0, 5.5), ..target };
    assert_eq!(dev.measure(1e6, me, &far, None, &mut rng), None);
    let behind = RelativeTarget { position: Vec2::new(-1.0, 0.5), ..target };
    assert_eq!(dev.measure(2e6, me, &behind, None, &mut rng), None);
}

#[test]
fn the_update_period_holds_the_last_value_between_samples() {
    // dt = 0.01 s, period 0.05 s: fresh values at steps 0, 5, 10, … only.
    let params = RelativeParams { bearing_noise: 0.1, update_period: 0.05, ..RelativeParams::IDEAL };
    let mut dev = RelativeDevice::new(params);
    let mut rng = stream(15, 2, Device::RelativeToPredecessor);
    let target = RelativeTarget { position: Vec2::new(0.0, 2.0), radius: 0.5, expected_bearing: FRAC_PI_2 };
    let mut last = None;
    for step in 0..100u32 {
        let m = dev.measure(f64::from(step) * 0.01, Pose::default(), &target, None, &mut rng);
        if step % 5 == 0 {
            assert_ne!(m, last, "step {step}: a fresh sample");
        } else {
            assert_eq!(m, last, "step {step}: held");
        }
        last = m;
    }
}

#[test]
fn alpha_is_minus_the_bearing_the_predecessor_measures() {
    let mut dev = RelativeDevice::new(RelativeParams { bearing_noise: 0.03, ..RelativeParams::IDEAL });
    let mut rng = stream(16, 1, Device::RelativeToFollower);
    let pred = Pose::new(0.0, 0.0, 0.4);
    let me = Pose::new(0.5, -1.8, 0.2);
    let target = RelativeTarget { position: me.position(), radius: 0.5, expected_bearing: -FRAC_PI_2 };
    let errors: Vec<f64> = (0..20_000)
        .map(|k| {
            let m = dev.measure(k as f64, pred, &target, None, &mut rng).unwrap();
            wrap_angle(alpha_from_bearing(m.bearing) - true_alpha(pred, me))
        })
        .collect();
    assert_normal_sample(&errors, 0.0, 0.03);
}

/// A follower at the origin heading +x with a Khepera ring (preset values, ring mode), its
/// predecessor a Khepera body at range `l` and bearing `beta`.
fn khepera_ring_estimate(ring: &mut RangeRing, l: f64, beta: f64) -> Option<(f64, f64)> {
    let me = Pose::default();
    let pred = Vec2::from_angle(beta) * l;
    let bodies = [(me.position(), KHEPERA_RADIUS), (pred, KHEPERA_RADIUS)];
    ring.measure(&RayWorld { wall: None, bodies: &bodies, skip: Some(0) }, me);
    let m = ring.estimate_relative(FRAC_PI_2, KHEPERA_RADIUS)?;
    let e = relative_error(m, me, pred);
    Some((e.range, e.bearing))
}

#[test]
fn ring_derived_relative_sensing_of_a_khepera_at_l_0_1() {
    let spec = Preset::Khepera.range(1.0, 0.0);
    let exact =
        RangeSpec { params: RangeParams { noise_abs: 0.0, resolution: 0.0, ..spec.params }, ..spec.clone() };

    // Geometry alone (noise-free readings), predecessor straight abeam at L = 0.1: only the
    // π/2 sensor sees it (gap 0.1 − 2·0.029 = 0.042 < 0.05), on its axis: exact.
    let mut ring = RangeRing::new(&exact, 0, 2);
    let (dd, db) = khepera_ring_estimate(&mut ring, 0.1, FRAC_PI_2).unwrap();
    assert!(dd.abs() < 1e-12 && db.abs() < 1e-12, "{dd} {db}");

    // Off abeam, the bearing is that of the sensors that see it: sweep β over π/2 ± 40°.
    let mut worst_bearing: f64 = 0.0;
    let mut worst_range: f64 = 0.0;
    let mut blind = Vec::new();
    for k in -40..=40 {
        let beta = FRAC_PI_2 + f64::from(k).to_radians();
        match khepera_ring_estimate(&mut ring, 0.1, beta) {
            Some((dd, db)) => {
                worst_bearing = worst_bearing.max(db.abs());
                worst_range = worst_range.max(dd.abs());
            }
            None => blind.push(k),
        }
    }
    eprintln!(
        "khepera ring, L = 0.1, noise-free, β = π/2 ± 40°: |Δβ| ≤ {:.1}°, |Δd| ≤ {:.2} mm, blind at {:?}°",
        worst_bearing.to_degrees(),
        1e3 * worst_range,
        blind
    );
    // At L = 0.1 each body is seen by one sensor at most (45° apart, 30° cones), so the
    // bearing is the nearest seeing sensor's angle: a sawtooth error of up to 22.5°, mean
    // |Δβ| ≈ 11°; the range is long by up to 8 mm where the rays graze the body. Between the
    // π/2 and π sensors (the ring's 90° gap) the body is not seen beyond π/2 + 22°.
    assert!(worst_bearing < 23f64.to_radians(), "{}", worst_bearing.to_degrees());
    assert!(worst_range < 0.0081, "{worst_range}");
    assert_eq!(blind, (23..=40).collect::<Vec<_>>());

    // With the preset's reading noise (σ = 1 % of full scale, 10-bit quantisation), abeam:
    // reading (0.01/0.042)² = 0.0567, so σ_d ≈ 0.042/2 · 0.01/0.0567 = 3.7 mm by the delta
    // method, a little less once the threshold 0.04 has cut the farthest readings (about 5 %
    // of them, Φ(−1.67)): 3.3 mm measured. The bearing stays exact (one sensor).
    let mut noisy = RangeRing::new(&spec, 3, 2);
    let n = 20_000;
    let samples: Vec<(f64, f64)> =
        (0..n).filter_map(|_| khepera_ring_estimate(&mut noisy, 0.1, FRAC_PI_2)).collect();
    let dd: Vec<f64> = samples.iter().map(|s| s.0).collect();
    let (mean, sd) = mean_std(&dd);
    let missing = n - samples.len();
    eprintln!(
        "khepera ring, L = 0.1, abeam, noisy: Δd mean {:.2} mm, σ {:.2} mm, Δβ max {:.2e} rad, \
         no estimate {:.1} %",
        1e3 * mean,
        1e3 * sd,
        samples.iter().map(|s| s.1.abs()).fold(0.0, f64::max),
        100.0 * missing as f64 / n as f64
    );
    assert!((sd - 0.0037).abs() < 0.0008, "σ_d {sd}");
    assert!(mean.abs() < 0.001, "mean {mean}");
    assert!(samples.iter().all(|s| s.1.abs() < 1e-12));
    assert_rate(missing, n, normal_cdf(-((0.01f64 / 0.042).powi(2) - 0.04) / 0.01));
}

// ---------------------------------------------------------------------------------------------
// Message link

fn msg(n: u64) -> PredecessorMessage {
    PredecessorMessage { v: n as f64, omega: 0.0, alpha: 0.0 }
}

#[test]
fn latency_delays_a_message_by_exactly_k_periods() {
    for latency in [0u32, 1, 3, 7] {
        let mut link = Link::new(LinkParams { latency, loss: 0.0 });
        let mut rng = stream(0, 1, Device::LinkToFollower);
        for n in 0..50u64 {
            link.send(msg(n), &mut rng);
            let got = link.receive();
            if n < u64::from(latency) {
                assert_eq!(got, None);
            } else {
                assert_eq!(got, Some(msg(n - u64::from(latency))), "latency {latency}, period {n}");
                assert_eq!(link.age(), Some(u64::from(latency)));
            }
        }
    }
}

#[test]
fn lost_messages_hold_the_last_value_at_the_configured_rate() {
    let mut link = Link::new(LinkParams { latency: 2, loss: 0.3 });
    let mut rng = stream(17, 1, Device::LinkToFollower);
    let n = 20_000u64;
    let mut stale = 0;
    let mut last = None;
    for k in 0..n {
        link.send(msg(k), &mut rng);
        let got = link.receive();
        if k >= 2 {
            match got {
                Some(m) if m == msg(k - 2) => {}
                other => {
                    // Lost: the follower keeps the newest message that did arrive.
                    stale += 1;
                    assert_eq!(other, last, "period {k}");
                }
            }
        }
        last = got;
    }
    assert_rate(stale, (n - 2) as usize, 0.3);
}

#[test]
fn periods_without_a_message_keep_the_latency_exact() {
    // Nothing sent in odd periods: the message of period n still arrives in period n + 2.
    let mut link = Link::new(LinkParams { latency: 2, loss: 0.0 });
    let mut rng = stream(0, 1, Device::LinkToFollower);
    let got: Vec<Option<f64>> = (0..8u64)
        .map(|n| {
            if n % 2 == 0 {
                link.send(msg(n), &mut rng);
            }
            link.receive().map(|m| m.v)
        })
        .collect();
    assert_eq!(got, [None, None, Some(0.0), Some(0.0), Some(2.0), Some(2.0), Some(4.0), Some(4.0)]);
}

// ---------------------------------------------------------------------------------------------
// Odometry

#[test]
fn ideal_odometry_follows_the_world_bit_for_bit() {
    let start = Pose::new(1.0, -2.0, 0.3);
    let mut odo = Odometry::new(start, OdometryParams::ideal(0.1));
    let mut rng = stream(0, 1, Device::Odometry);
    let before = rng.clone();
    let mut world = start;
    let mut cmds = stream(18, 1, Device::Range(0));
    for _ in 0..5000 {
        let c = Command::new(cmds.uniform_in(-1.0, 2.0), cmds.uniform_in(-3.0, 3.0));
        world = arc_step(world, c.v, c.omega, 0.01);
        assert_eq!(odo.update(c, 0.01, &mut rng), world);
    }
    assert_eq!(rng, before);
}

#[test]
fn encoder_quantisation_does_not_accumulate() {
    // 0.37 ticks per period for 10 000 periods: 3700 ticks. Per-period rounding would lose up
    // to half a tick each period; whole ticks of the cumulative travel stay within one tick.
    let res = 1e-3;
    let mut odo =
        Odometry::new(Pose::default(), OdometryParams { resolution: res, slip: 0.0, wheel_base: 0.1 });
    let mut rng = stream(0, 1, Device::Odometry);
    let dt = 0.01;
    let v = 0.37 * res / dt;
    let mut pose = Pose::default();
    for _ in 0..10_000 {
        pose = odo.update(Command::new(v, 0.0), dt, &mut rng);
    }
    assert!((pose.x - 3.7).abs() <= res, "{}", pose.x);
    assert_eq!(pose.phi, 0.0);

    // Turning on the spot: wheels at ∓ω b/2; the heading error stays within 2 ticks / b.
    let mut odo =
        Odometry::new(Pose::default(), OdometryParams { resolution: res, slip: 0.0, wheel_base: 0.1 });
    let mut heading = 0.0;
    for _ in 0..10_000 {
        heading = odo.update(Command::new(0.0, 0.0123), dt, &mut rng).phi;
    }
    assert!(wrap_angle(heading - 1.23).abs() <= 2.0 * res / 0.1, "{heading}");
}

#[test]
fn slip_drift_has_the_predicted_spread() {
    // Straight at v for N periods of travel d = v·dt per wheel, slip σ: the heading error is
    // Σ (d z_r − d z_l) σ / b, so its σ is √(2N)·dσ/b; the distance error Σ d(z_l + z_r)σ/2
    // has σ √(N/2)·dσ. Over M runs, each checked as a normal sample.
    let (n, m) = (100, 4000);
    let (v, dt, sigma, b) = (0.5, 0.01, 0.05, 0.1);
    let d = v * dt;
    let mut heading = Vec::with_capacity(m);
    let mut along = Vec::with_capacity(m);
    for run in 0..m {
        let mut odo =
            Odometry::new(Pose::default(), OdometryParams { resolution: 0.0, slip: sigma, wheel_base: b });
        let mut rng = stream(run as u64, 1, Device::Odometry);
        let mut pose = Pose::default();
        for _ in 0..n {
            pose = odo.update(Command::new(v, 0.0), dt, &mut rng);
        }
        heading.push(pose.phi);
        along.push(pose.x - v * dt * n as f64);
    }
    let nf = n as f64;
    assert_normal_sample(&heading, 0.0, (2.0 * nf).sqrt() * d * sigma / b);
    // The distance error also has a second-order part from the heading: x = Σ Δs_k cos φ̄_k
    // with φ̄_k the chord direction, of variance q²(2(k − 1) + 1/2), q = dσ/b; so
    // E[x error] ≈ −(d q²/2) Σ_k (2(k − 1) + 1/2) = −(d q²/2)(N² − N/2) = −1.55e-4 here, which is
    // as large as the bound on the mean (5σ/√M = 1.4e-4) and must be part of the expectation.
    let q = d * sigma / b;
    assert_normal_sample(&along, -0.5 * d * q * q * (nf * nf - 0.5 * nf), (nf / 2.0).sqrt() * d * sigma);
}

// ---------------------------------------------------------------------------------------------
// Scenario keys

const BASE: &str = r#"
name = "base"
duration = 10.0
dt = 0.1

[wall]
shape = "polyline"
points = [[-10.0, 0.0], [100.0, 0.0]]

[leader]
mode = "servo"
start = [0.0, -2.0, 0.0]
wall_side = "left"
wall_distance = 2.0

[formation]
followers = 2
spacing = 2.0
"#;

fn with(overrides: &[&str]) -> Result<Scenario, ScenarioError> {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    load_text(BASE, &overrides, None).map(|(s, _)| s)
}

#[track_caller]
fn rejected(overrides: &[&str], expected: &str) {
    let msg = with(overrides).expect_err("expected an error").to_string();
    assert!(!msg.contains('\n'), "{msg}");
    assert_eq!(msg, expected);
}

#[test]
fn without_a_sensing_section_everything_is_todays_ideal() {
    let s = with(&[]).unwrap();
    let LeaderMode::Servo(servo) = &s.leader.mode else { panic!() };
    assert_eq!(s.sensing.preset, Preset::Ideal);
    // The sensors of today's loop: 0, σ_w π/4, σ_w π/2 with σ_w = +1 (wall on the left).
    assert_eq!(s.sensing.range, Preset::Ideal.range(1.0, servo.wall_sensor_range));
    assert_eq!(
        s.sensing.range.mounts.iter().map(|m| m.angle).collect::<Vec<_>>(),
        [0.0, FRAC_PI_4, FRAC_PI_2]
    );
    assert!(!s.sensing.range.params.detect_robots);
    assert_eq!(s.sensing.relative, RelativeParams::IDEAL);
    assert_eq!(s.sensing.link, LinkParams::default());
    assert!(s.sensing.odometry.is_ideal());
    // No actuators: the wheel base is the body's diameter.
    assert_eq!(s.sensing.odometry.wheel_base, 2.0 * s.leader.radius);
    // The wall on the right mirrors the mounts.
    let right = with(&["leader.wall_side=\"right\"", "leader.start=[0.0, 2.0, 0.0]"]).unwrap();
    assert_eq!(
        right.sensing.range.mounts.iter().map(|m| m.angle).collect::<Vec<_>>(),
        [0.0, -FRAC_PI_4, -FRAC_PI_2]
    );
    // An empty section is the same.
    assert_eq!(with(&["sensing={}"]).unwrap().sensing, s.sensing);
}

#[test]
fn presets_resolve_and_explicit_keys_override_them() {
    let s = with(&["sensing.preset=\"robotarium\"", "sensing.range.dropout=0.5", "sensing.link.latency=3"])
        .unwrap();
    assert_eq!(s.sensing.preset, Preset::Robotarium);
    assert_eq!(s.sensing.range.mounts, Preset::Robotarium.range(1.0, 0.0).mounts);
    assert_eq!(s.sensing.range.params.dropout, 0.5);
    assert_eq!(s.sensing.range.params.outlier, 0.014);
    assert_eq!(s.sensing.link.latency, 3);
    assert_eq!(s.sensing.odometry.resolution, swath_sim::sensing::range::ROBOTARIUM_TICK);

    let s = with(&[
        "sensing.preset=\"khepera\"",
        "sensing.range.mounts=[0.0, { angle = 1.5, x = 0.01 }, { angle = -1.5, x = 0.01, y = -0.02 }]",
        "sensing.range.aperture=0.0",
        "sensing.range.rays=1",
        "sensing.relative.mode=\"ring\"",
        "sensing.relative.update_period=0.2",
        "sensing.odometry.slip=0.01",
    ])
    .unwrap();
    let r = &s.sensing.range;
    assert_eq!(
        r.mounts,
        [
            Mount::at_centre(0.0),
            Mount { angle: 1.5, position: Vec2::new(0.01, 0.0) },
            Mount { angle: -1.5, position: Vec2::new(0.01, -0.02) }
        ]
    );
    assert_eq!((r.params.aperture, r.params.rays, r.params.response), (0.0, 1, Response::KheperaIr));
    assert_eq!(s.sensing.relative.mode, RelativeMode::Ring);
    assert_eq!(s.sensing.relative.update_period, 0.2);
    assert_eq!(s.sensing.odometry.slip, 0.01);
    assert_eq!(s.sensing.odometry.resolution, swath_sim::sensing::range::KHEPERA_TICK);

    // Ring mode turns detect_robots on for the ideal preset; the wheel base comes from
    // [actuators] when present.
    let s =
        with(&["sensing.relative.mode=\"ring\"", "actuators={ wheel_base = 0.3, max_wheel_speed = 2.0 }"])
            .unwrap();
    assert!(s.sensing.range.params.detect_robots);
    assert_eq!(s.sensing.odometry.wheel_base, 0.3);

    // A scripted leader's ideal range is 3 × spacing.
    let scripted = load_text(
        "name = \"s\"\nduration = 1.0\ndt = 0.1\n[leader]\nmode = \"scripted\"\nstart = [0.0, 0.0, 0.0]\n\
         commands = [[0.0, 1.0, 0.0]]\n[formation]\nfollowers = 1\nspacing = 2.0\n",
        &[],
        None,
    )
    .unwrap()
    .0;
    assert_eq!(scripted.sensing.range.params.max_range, 6.0);
}

#[test]
fn a_sensing_section_round_trips_through_the_toml_as_run() {
    let overrides: Vec<String> =
        ["sensing.preset=\"lidar\"", "sensing.range.noise_rel=0.01", "sensing.link.loss=0.1"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let (s, as_run) = load_text(BASE, &overrides, None).unwrap();
    assert_eq!(Scenario::from_toml_str(&as_run).unwrap(), s);
    assert_eq!(s.sensing.range.params.noise_rel, 0.01);
    assert_eq!(s.sensing.link.loss, 0.1);
}

#[test]
fn bad_sensing_parameters_are_rejected_with_the_key_named() {
    rejected(&["sensing.range.dropout=1.5"], "sensing.range.dropout = 1.5: must be in [0, 1]");
    rejected(&["sensing.range.outlier=-0.1"], "sensing.range.outlier = -0.1: must be in [0, 1]");
    rejected(&["sensing.link.loss=nan"], "sensing.link.loss = NaN: must be in [0, 1]");
    rejected(&["sensing.range.min_range=-1.0"], "sensing.range.min_range = -1: must be >= 0");
    rejected(
        &["sensing.range.min_range=3.0", "sensing.range.max_range=3.0"],
        "sensing.range.max_range = 3: must be > sensing.range.min_range (3)",
    );
    rejected(&["sensing.range.max_range=-2.0"], "sensing.range.max_range = -2: must be > 0");
    rejected(&["sensing.range.noise_abs=nan"], "sensing.range.noise_abs = NaN: must be finite and >= 0");
    rejected(&["sensing.range.noise_rel=inf"], "sensing.range.noise_rel = inf: must be finite and >= 0");
    rejected(&["sensing.range.aperture=-0.1"], "sensing.range.aperture = -0.1: must be >= 0");
    rejected(
        &["sensing.range.aperture=7.0", "sensing.range.rays=3"],
        "sensing.range.aperture = 7: must be in [0, 2π]",
    );
    rejected(&["sensing.range.rays=0"], "sensing.range.rays = 0: must be in 1..=1000");
    rejected(
        &["sensing.range.aperture=0.5"],
        "sensing.range.rays = 1: must be >= 2 with sensing.range.aperture = 0.5 > 0 \
         (one ray is aperture = 0)",
    );
    rejected(
        &["sensing.range.rays=5"],
        "sensing.range.rays = 5: must be 1 with sensing.range.aperture = 0 \
         (more rays need a cone: aperture > 0)",
    );
    rejected(&["sensing.range.mounts=[]"], "sensing.range.mounts = 0 entries: must be 1 to 3600 entries");
    rejected(&["sensing.range.mounts=[0.0, nan]"], "sensing.range.mounts[1] = NaN: must be finite");
    rejected(
        &["sensing.range.response=\"khepera_ir\""],
        "sensing.range.min_range = 0: must be > 0 with sensing.range.response = \"khepera_ir\" \
         (the saturation distance)",
    );
    rejected(&["sensing.link.latency=1001"], "sensing.link.latency = 1001: must be in 0..=1000");
    rejected(&["sensing.link.latency=-1"], "sensing.link.latency = -1: must be in 0..=1000");
    rejected(&["sensing.relative.fov=0.0"], "sensing.relative.fov = 0: must be > 0");
    rejected(&["sensing.relative.fov=7.0"], "sensing.relative.fov = 7: must be in (0, 2π]");
    rejected(&["sensing.relative.max_range=0.0"], "sensing.relative.max_range = 0: must be > 0");
    rejected(&["sensing.relative.update_period=-1.0"], "sensing.relative.update_period = -1: must be >= 0");
    rejected(&["sensing.relative.bearing_noise=-0.1"], "sensing.relative.bearing_noise = -0.1: must be >= 0");
    rejected(&["sensing.odometry.resolution=-0.001"], "sensing.odometry.resolution = -0.001: must be >= 0");
    rejected(&["sensing.odometry.slip=nan"], "sensing.odometry.slip = NaN: must be finite and >= 0");
    rejected(
        &["sensing.relative.mode=\"ring\"", "sensing.relative.range_noise=0.1"],
        "sensing.relative.range_noise: not applicable, only used when \
         sensing.relative.mode = \"range_bearing\" (this one is \"ring\": \
         the ring's own noise and range apply)",
    );
    rejected(
        &["sensing.relative.mode=\"ring\"", "sensing.range.detect_robots=false"],
        "sensing.range.detect_robots = false: must be true with sensing.relative.mode = \"ring\" \
         (the ring must see the neighbours' bodies)",
    );
    // Shape errors from stage one name the key too.
    for (overrides, key) in [
        (&["sensing.preset=\"roomba\""][..], "sensing.preset"),
        (&["sensing.range.spread=1.0"][..], "sensing.range"),
        (&["sensing.range.response=\"sonar\""][..], "sensing.range.response"),
        (&["sensing.range.mounts=[{ angle = 1.0, z = 2.0 }]"][..], "sensing.range.mounts"),
        (&["sensing.relative.mode=\"gps\""][..], "sensing.relative.mode"),
        (&["sensing.link.latency=0.5"][..], "sensing.link.latency"),
    ] {
        let msg = with(overrides).expect_err("expected an error").to_string();
        assert!(msg.contains(key), "{overrides:?}: {msg}");
        assert!(!msg.contains('\n'), "{msg}");
    }
}

#[test]
fn every_preset_builds_a_valid_scenario() {
    for preset in ["ideal", "khepera", "robotarium", "lidar"] {
        let s = with(&[&format!("sensing.preset=\"{preset}\"")]).unwrap_or_else(|e| panic!("{preset}: {e}"));
        assert_eq!(s.sensing.preset.name(), preset);
        let p = &s.sensing.range.params;
        assert!(p.max_range > p.min_range && (p.aperture == 0.0) == (p.rays == 1));
        // Every mount streams from its own device.
        let ring = RangeRing::new(&s.sensing.range, s.seed, 1);
        assert_eq!(ring.sensors().len(), s.sensing.range.mounts.len());
    }
}
