//! Waypoint follower: the 0.45 m switch, the heading, and the stop at the goal.

use vtla_datagen::antmaze::{Follower, FollowerParams};

#[test]
fn switches_inside_045_and_steers_at_the_waypoint() {
    let mut f = Follower::new(FollowerParams::default(), vec![[1.0, 0.0], [1.0, 3.0]]);
    let (h, s) = f.command([0.5, 0.0]); // 0.5 m away: keep waypoint 0
    assert_eq!(f.current(), 0);
    assert!(h.abs() < 1e-12 && s == 1.0);
    let (h, _) = f.command([0.56, 0.0]); // 0.44 m: switch, steer at (1, 3)
    assert_eq!(f.current(), 1);
    assert!((h - (3.0f64).atan2(0.44)).abs() < 1e-12);
}

#[test]
fn slows_and_stops_at_the_final_waypoint() {
    let p = FollowerParams::default();
    let mut f = Follower::new(p.clone(), vec![[0.0, 0.0]]);
    assert_eq!(f.command([3.0, 0.0]).1, 1.0);
    assert!((f.command([0.5, 0.0]).1 - 0.5 / p.slow_radius).abs() < 1e-12);
    assert_eq!(f.command([0.1, 0.0]).1, 0.0);
    // the final waypoint is never switched away from
    assert_eq!(f.current(), 0);
}
