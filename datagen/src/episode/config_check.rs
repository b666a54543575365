//! The range checks of every number of a [`DatasetConfig`], run before anything
//! is written: the first value out of range is an
//! [`EpisodeWriteError::ConfigValue`] naming its dotted key, the value and
//! what is allowed.
//!
//! Every comparison is written so that NaN fails it.

use super::config::DatasetConfig;
use super::error::{EpisodeWriteError, Result};
use crate::antmaze::{FollowerParams, GaitParams};
use crate::panda::{SceneConfig, SolverConfig};

/// The x and y extent of the Panda table top (m, world frame), where
/// targets may be placed.
const TABLE_X: [f64; 2] = [0.0, 0.9];
const TABLE_Y: [f64; 2] = [-0.75, 0.75];

fn bad(key: &str, value: impl std::fmt::Display, allowed: impl Into<String>) -> EpisodeWriteError {
    EpisodeWriteError::ConfigValue {
        key: key.to_owned(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

fn pair(v: [f64; 2]) -> String {
    format!("[{}, {}]", v[0], v[1])
}

/// `v > 0`, finite.
fn positive(key: &str, v: f64) -> Result<()> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(bad(key, v, "a finite number > 0"))
    }
}

/// `v >= 0`, finite.
fn non_negative(key: &str, v: f64) -> Result<()> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(bad(key, v, "a finite number >= 0"))
    }
}

/// `lo <= v <= hi`.
fn within(key: &str, v: f64, [lo, hi]: [f64; 2]) -> Result<()> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(bad(key, v, format!("a number in [{lo}, {hi}]")))
    }
}

/// `lo < v <= hi`.
fn within_open_low(key: &str, v: f64, [lo, hi]: [f64; 2]) -> Result<()> {
    if v > lo && v <= hi {
        Ok(())
    } else {
        Err(bad(key, v, format!("a number in ({lo}, {hi}]")))
    }
}

/// A range `[a, b]` with `lo <= a <= b <= hi`.
fn range_in(key: &str, v: [f64; 2], [lo, hi]: [f64; 2]) -> Result<()> {
    if v[0] >= lo && v[0] <= v[1] && v[1] <= hi {
        Ok(())
    } else {
        Err(bad(
            key,
            pair(v),
            format!("[lo, hi] with {lo} <= lo <= hi <= {hi}"),
        ))
    }
}

/// A range `[a, b]` with `0 < a <= b`, finite.
fn positive_range(key: &str, v: [f64; 2]) -> Result<()> {
    if v[0] > 0.0 && v[0] <= v[1] && v[1].is_finite() {
        Ok(())
    } else {
        Err(bad(key, pair(v), "[lo, hi] with 0 < lo <= hi, finite"))
    }
}

/// A count `n >= min`.
fn at_least(key: &str, n: u64, min: u64) -> Result<()> {
    if n >= min {
        Ok(())
    } else {
        Err(bad(key, n, format!("an integer >= {min}")))
    }
}

fn count(key: &str, n: usize, min: u64) -> Result<()> {
    at_least(key, n as u64, min)
}

fn check_scene(s: &SceneConfig) -> Result<()> {
    let k = |name: &str| format!("panda.scene.{name}");
    positive_range(&k("cube_half_size"), s.cube_half_size)?;
    range_in(&k("target_x"), s.target_x, TABLE_X)?;
    range_in(&k("target_y"), s.target_y, TABLE_Y)?;
    range_in(&k("or_target_x"), s.or_target_x, TABLE_X)?;
    range_in(&k("or_target_y"), s.or_target_y, TABLE_Y)?;
    positive_range(&k("obstacle_radius"), s.obstacle_radius)?;
    if s.obstacle_count_probs.is_empty() {
        return Err(bad(
            &k("obstacle_count_probs"),
            "[]",
            "a non-empty list of probabilities in [0, 1] with a positive sum",
        ));
    }
    for (i, &p) in s.obstacle_count_probs.iter().enumerate() {
        within(
            &format!("{}[{i}]", k("obstacle_count_probs")),
            p,
            [0.0, 1.0],
        )?;
    }
    let total: f64 = s.obstacle_count_probs.iter().sum();
    if total <= 0.0 {
        return Err(bad(
            &k("obstacle_count_probs"),
            format!("{:?}", s.obstacle_count_probs),
            "probabilities in [0, 1] with a positive sum",
        ));
    }
    within(&k("float_probability"), s.float_probability, [0.0, 1.0])?;
    range_in(&k("float_height"), s.float_height, [0.0, f64::MAX])?;
    non_negative(&k("min_gap"), s.min_gap)?;
    non_negative(&k("skeleton_clearance"), s.skeleton_clearance)?;
    count(&k("max_attempts"), s.max_attempts, 1)
}

fn check_solver(s: &SolverConfig) -> Result<()> {
    let k = |name: &str| format!("panda.solver.{name}");
    count(&k("candidates"), s.candidates, 1)?;
    count(&k("plans_per_candidate"), s.plans_per_candidate, 1)?;
    count(&k("iterations"), s.iterations, 1)?;
    count(&k("check_every"), s.check_every, 1)?;
    count(&k("keep"), s.keep, 1)?;
    positive(&k("learning_rate"), s.learning_rate)?;
    positive(&k("tau"), s.tau)?;
    non_negative(&k("margin"), s.margin)?;
    non_negative(&k("collision_margin"), s.collision_margin)?;
    non_negative(&k("w_collision"), s.w_collision)?;
    non_negative(&k("w_zone"), s.w_zone)?;
    non_negative(&k("zone_margin"), s.zone_margin)?;
    non_negative(&k("w_limits"), s.w_limits)?;
    non_negative(&k("w_smooth"), s.w_smooth)?;
    // Controls are tanh(raw) rad/s: a warm start at or above 1 rad/s cannot be represented.
    within_open_low(&k("warm_speed"), s.warm_speed, [0.0, 0.999])
}

fn check_gait(g: &GaitParams) -> Result<()> {
    let k = |name: &str| format!("antmaze.gait.{name}");
    positive(&k("frequency"), g.frequency)?;
    non_negative(&k("hip_amplitude"), g.hip_amplitude)?;
    non_negative(&k("ankle_base"), g.ankle_base)?;
    non_negative(&k("ankle_lift"), g.ankle_lift)?;
    non_negative(&k("ankle_push"), g.ankle_push)?;
    within(
        &k("ankle_phase"),
        g.ankle_phase,
        [-std::f64::consts::PI, std::f64::consts::PI],
    )?;
    non_negative(&k("kp"), g.kp)?;
    non_negative(&k("kd"), g.kd)?;
    non_negative(&k("stand_kp"), g.stand_kp)?;
    non_negative(&k("stand_kd"), g.stand_kd)?;
    non_negative(&k("yaw_gain"), g.yaw_gain)?;
    within(&k("turn_weight"), g.turn_weight, [0.0, 1.0])
}

fn check_follower(f: &FollowerParams) -> Result<()> {
    let k = |name: &str| format!("antmaze.follower.{name}");
    positive(&k("switch_radius"), f.switch_radius)?;
    non_negative(&k("jitter"), f.jitter)?;
    positive(&k("cruise_speed"), f.cruise_speed)?;
    non_negative(&k("corner_speed"), f.corner_speed)?;
    non_negative(&k("reverse_speed"), f.reverse_speed)?;
    positive(&k("brake"), f.brake)?;
    non_negative(&k("velocity_gain"), f.velocity_gain)?;
    non_negative(&k("velocity_filter"), f.velocity_filter)?;
    non_negative(&k("lookahead"), f.lookahead)?;
    within(&k("exact_lookahead"), f.exact_lookahead, [0.0, 1.0])?;
    non_negative(&k("stop_radius"), f.stop_radius)?;
    if !(f.hold_radius >= f.stop_radius && f.hold_radius.is_finite()) {
        return Err(bad(
            &k("hold_radius"),
            f.hold_radius,
            format!("a finite number >= stop_radius ({})", f.stop_radius),
        ));
    }
    if !(f.slow_radius > f.stop_radius && f.slow_radius.is_finite()) {
        return Err(bad(
            &k("slow_radius"),
            f.slow_radius,
            format!("a finite number > stop_radius ({})", f.stop_radius),
        ));
    }
    within(&k("min_speed"), f.min_speed, [0.0, 1.0])
}

/// Checks every number of `cfg` (see the module docs).
pub(super) fn check_numbers(cfg: &DatasetConfig) -> Result<()> {
    at_least("records", cfg.records, 1)?;
    at_least("records_per_file", cfg.records_per_file, 1)?;
    // 0 means the domain's default side.
    if cfg.resolution != 0 && !(8..=4096).contains(&cfg.resolution) {
        return Err(bad(
            "resolution",
            cfg.resolution,
            "0 (the domain's default) or 8..=4096 pixels",
        ));
    }
    check_scene(&cfg.panda.scene)?;
    check_solver(&cfg.panda.solver)?;
    count("antmaze.demos_per_record", cfg.antmaze.demos_per_record, 1)?;
    count(
        "antmaze.rollouts_per_record",
        cfg.antmaze.rollouts_per_record,
        1,
    )?;
    check_gait(&cfg.antmaze.gait)?;
    check_follower(&cfg.antmaze.follower)
}
