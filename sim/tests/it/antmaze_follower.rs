//! Waypoint follower: the 0.45 m switch, the heading, corner cutting,
//! braking before the goal, and the hold at the goal.

use vtla_sim::antmaze::{Follower, FollowerParams};

const REST: [f64; 2] = [0.0, 0.0];

/// The control law without corner cutting or velocity filtering, with
/// velocity feedback gain 1 (the closed forms below are for these).
fn plain() -> FollowerParams {
    FollowerParams {
        lookahead: 0.0,
        velocity_filter: 0.0,
        velocity_gain: 1.0,
        ..FollowerParams::default()
    }
}

#[test]
fn switches_inside_045_and_steers_at_the_waypoint() {
    let mut f = Follower::new(plain(), vec![[1.0, 0.0], [1.0, 3.0]]);
    let (h, s) = f.command([0.5, 0.0], REST); // 0.5 m away: keep waypoint 0
    assert_eq!(f.current(), 0);
    assert!(h.abs() < 1e-12 && s == 1.0);
    let (h, _) = f.command([0.56, 0.0], REST); // 0.44 m: switch, steer at (1, 3)
    assert_eq!(f.current(), 1);
    assert!((h - (3.0f64).atan2(0.44)).abs() < 1e-12);
}

/// Closed forms of the control law at the last waypoint, for an ant at rest
/// (`u = (1 + k) v_lim e / cruise`) and for one moving at the desired
/// velocity (`u = v_lim e / cruise`).
#[test]
fn slows_and_stops_at_the_final_waypoint() {
    let p = plain();
    let mut f = Follower::new(p.clone(), vec![[0.0, 0.0]]);
    // 3 m away: the limit is the cruise speed; at rest the command saturates
    assert_eq!(f.command([3.0, 0.0], REST).1, 1.0);
    // 0.5 m away: v_lim = min(sqrt(2 brake (d - stop)), cruise d / slow)
    let d: f64 = 0.5;
    let v_lim = (2.0 * p.brake * (d - p.stop_radius))
        .sqrt()
        .min(p.cruise_speed * d / p.slow_radius);
    let (h, s) = f.command([d, 0.0], REST);
    assert!((h.abs() - std::f64::consts::PI).abs() < 1e-12, "{h}");
    assert!(
        (s - ((1.0 + p.velocity_gain) * v_lim / p.cruise_speed).min(1.0)).abs() < 1e-12,
        "{s}"
    );
    let (_, s) = f.command([d, 0.0], [-v_lim, 0.0]);
    assert!((s - v_lim / p.cruise_speed).abs() < 1e-12, "{s}");
    // inside the stop radius: hold, and keep holding up to the hold radius
    assert_eq!(f.command([0.1, 0.0], REST).1, 0.0);
    assert!(f.holding());
    assert_eq!(f.command([0.25, 0.0], REST).1, 0.0);
    // drifted beyond the hold radius: walk back, at least at min_speed
    let (h, s) = f.command([0.4, 0.0], REST);
    assert!(!f.holding());
    assert!(s >= p.min_speed && (h.abs() - std::f64::consts::PI).abs() < 1e-12);
    // the final waypoint is never switched away from
    assert_eq!(f.current(), 0);
}

/// An ant running at 3 m/s towards a goal 0.4 m ahead is over the speed
/// limit there (min(sqrt(2 brake (0.4 - stop)), cruise 0.4 / slow) = 1.2
/// m/s with the defaults), by more than the limit itself: the command `v_lim +
/// (v_lim - 3)` points against its motion. Far from the goal at the same
/// speed it is pushed on.
#[test]
fn brakes_when_too_fast_for_the_distance_left() {
    let p = plain();
    let d: f64 = 0.4;
    let v_lim = (2.0 * p.brake * (d - p.stop_radius))
        .sqrt()
        .min(p.cruise_speed * d / p.slow_radius);
    assert!(2.0 * v_lim < 3.0, "{v_lim}");
    let mut f = Follower::new(p.clone(), vec![[0.0, 0.0]]);
    let (h, _) = f.command([-d, 0.0], [3.0, 0.0]);
    assert!((h.abs() - std::f64::consts::PI).abs() < 1e-9, "{h}");
    let mut f = Follower::new(p, vec![[0.0, 0.0]]);
    let (h, s) = f.command([-5.0, 0.0], [3.0, 0.0]);
    assert!(h.abs() < 1e-12 && s > 0.9, "{h} {s}");
}

/// With look-ahead `L` = 2 m, 0.5 m before a right-angle corner at (1, 0)
/// whose next segment runs to (1, 3), the ant steers at (1, 1.5); at a goal
/// marked exact it cuts with the smaller exact look-ahead; once beyond the corner's
/// perpendicular line the next waypoint is taken.
#[test]
fn cuts_right_angle_corners_less_at_exact_waypoints() {
    let p = FollowerParams {
        lookahead: 2.0,
        ..plain()
    };
    let wps = vec![[1.0, 0.0], [1.0, 3.0]];
    let mut f = Follower::new(p.clone(), wps.clone());
    let (h, _) = f.command([0.5, 0.0], REST);
    assert!((h - 1.5f64.atan2(0.5)).abs() < 1e-12, "{h}");
    assert_eq!(f.current(), 0);
    // marked exact: the smaller look-ahead (0.8 m by default), so from
    // 1 m away the ant steers at the waypoint, from 0.5 m at (1, 0.3)
    let mut f = Follower::new(p.clone(), wps.clone()).with_exact(vec![true, true]);
    let (h, _) = f.command([0.0, 0.0], REST);
    assert!(h.abs() < 1e-12, "{h}");
    let (h, _) = f.command([0.5, 0.0], REST);
    let rise = p.exact_lookahead - 0.5;
    assert!((h - rise.atan2(0.5)).abs() < 1e-12, "{h}");
    let mut f = Follower::new(p, wps);
    f.command([0.9, 0.2], REST); // 0.22 m from (1, 0): switch inside 0.45 m
    assert_eq!(f.current(), 1);
}

/// A reversal (the path turns back by 180 degrees) is not cut: the ant
/// steers at the waypoint itself.
#[test]
fn does_not_cut_reversals() {
    let p = FollowerParams {
        lookahead: 2.0,
        ..plain()
    };
    let mut f = Follower::new(p, vec![[1.0, 0.0], [-3.0, 0.0]]);
    let (h, _) = f.command([0.0, 0.3], REST);
    assert!((h - (-0.3f64).atan2(1.0)).abs() < 1e-12, "{h}");
    assert_eq!(f.current(), 0);
}

#[test]
fn turn_speed_interpolates_cruise_corner_and_reverse() {
    let p = FollowerParams::default();
    let pi = std::f64::consts::PI;
    assert!((p.turn_speed(0.0) - p.cruise_speed).abs() < 1e-12);
    assert!((p.turn_speed(pi / 2.0) - p.corner_speed).abs() < 1e-12);
    assert!((p.turn_speed(pi) - p.reverse_speed).abs() < 1e-12);
    let mid = 0.5 * (p.cruise_speed + p.corner_speed);
    assert!((p.turn_speed(pi / 4.0) - mid).abs() < 1e-12);
}
