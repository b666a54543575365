//! [`Gait`]: a central pattern generator for the ant with heading and speed inputs.
//!
//! One phase oscillator drives a trot: diagonal legs 1 and 3 in phase, legs 2
//! and 4 half a cycle later. The gait is omnidirectional: the torso keeps a
//! fixed yaw (a proportional yaw loop, [`GaitParams::yaw_gain`]) and the walking
//! direction enters through the hip amplitudes. A hip rotation moves its foot
//! along the leg's tangent `t_i = z x d_i` (`d_i` the leg's diagonal), so
//! leg `i` sweeps with amplitude `A_i = A (sqrt(2) v . t_i + c_w w)` where `v` is
//! the commanded velocity direction in the torso frame (scaled by the speed input)
//! and `w` the yaw-rate command. In the stance half of its cycle a foot is
//! pressed down (ankle at `base`) while its hip sweeps backward; in the swing
//! half the ankle lifts (towards the 30 deg limit) while the hip swings forward.
//! A joint-space PD turns the targets into the 8 actions (clamped to [-1, 1]).

use super::ant::{ACT_DIM, ACTUATOR_ORDER, ANKLE_SIGN, CONTROL_DT, LEG_SIGNS, OBS_DIM};

/// Gait parameters.
///
/// The defaults came from a grid search over frequency, PD gains and ankle
/// profile that maximised the slowest of the four axis headings on open floor
/// without the torso touching the ground. Measured with `tools/bench-antmaze`:
/// 1.2-1.6 m/s on open floor (steps 100..400) and 1.07 m/s from standing start
/// to stop over the 20 m straight corridor (3,1) -> (3,6) of the large maze.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitParams {
    /// Stepping frequency (Hz) (default: 1.75).
    pub frequency: f64,
    /// Hip sweep amplitude at full speed (rad) (default: 0.5).
    pub hip_amplitude: f64,
    /// Stance ankle angle magnitude (rad) (default: 0.7).
    pub ankle_base: f64,
    /// Ankle lift in swing (rad, subtracted from the base) (default: 0.3).
    pub ankle_lift: f64,
    /// PD stiffness (action per rad) (default: 4.0).
    pub kp: f64,
    /// PD damping (action per rad/s) (default: 0.15).
    pub kd: f64,
    /// Yaw-rate command per rad of yaw error (default: 2.0).
    pub yaw_gain: f64,
    /// Weight of the yaw-rate command in the hip amplitudes (default: 0.5).
    pub turn_weight: f64,
}

impl Default for GaitParams {
    fn default() -> Self {
        GaitParams {
            frequency: 1.75,
            hip_amplitude: 0.5,
            ankle_base: 0.7,
            ankle_lift: 0.3,
            kp: 4.0,
            kd: 0.15,
            yaw_gain: 2.0,
            turn_weight: 0.5,
        }
    }
}

/// The pattern generator state: parameters, phase and the yaw to hold.
#[derive(Clone, Debug)]
pub struct Gait {
    /// Parameters.
    pub params: GaitParams,
    phase: f64,
    yaw_target: f64,
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut a = a % tau;
    if a > std::f64::consts::PI {
        a -= tau;
    } else if a <= -std::f64::consts::PI {
        a += tau;
    }
    a
}

impl Gait {
    /// A gait at phase 0 holding yaw `yaw_target`.
    pub fn new(params: GaitParams, yaw_target: f64) -> Self {
        Gait {
            params,
            phase: 0.0,
            yaw_target,
        }
    }

    /// Joint targets (qpos order) for a commanded world-frame direction
    /// `heading` (rad), `speed` in [0, 1] and the torso `yaw`; advances the phase
    /// by one control step.
    pub fn targets(&mut self, heading: f64, speed: f64, yaw: f64) -> [f64; ACT_DIM] {
        let p = &self.params;
        let speed = speed.clamp(0.0, 1.0);
        let rel = heading - yaw;
        let (vx, vy) = (speed * rel.cos(), speed * rel.sin());
        let w = (p.yaw_gain * wrap_angle(self.yaw_target - yaw)).clamp(-1.0, 1.0);
        let activity = speed.max(w.abs()).min(1.0);
        let mut q = [0.0; ACT_DIM];
        for (leg, [sx, sy]) in LEG_SIGNS.into_iter().enumerate() {
            // tangent t = z x d / |d| = (-sy, sx)/sqrt 2; sqrt 2 v.t = -sy vx + sx vy
            let along = -sy * vx + sx * vy;
            let amp = (p.hip_amplitude * (along + p.turn_weight * w))
                .clamp(-p.hip_amplitude, p.hip_amplitude);
            let phi = self.phase
                + if leg % 2 == 0 {
                    0.0
                } else {
                    std::f64::consts::PI
                };
            let swing = (-phi.sin()).max(0.0);
            q[2 * leg] = amp * phi.cos();
            q[2 * leg + 1] = ANKLE_SIGN[leg] * (p.ankle_base - activity * p.ankle_lift * swing);
        }
        self.phase =
            (self.phase + std::f64::consts::TAU * p.frequency * CONTROL_DT) % std::f64::consts::TAU;
        q
    }

    /// PD actions ([`ACTUATOR_ORDER`], clamped to [-1, 1]) tracking `targets`
    /// from observation `obs` (joint angles at 7..15, velocities at 21..29).
    pub fn actions(&self, targets: &[f64; ACT_DIM], obs: &[f64; OBS_DIM]) -> [f64; ACT_DIM] {
        let mut a = [0.0; ACT_DIM];
        for (i, &j) in ACTUATOR_ORDER.iter().enumerate() {
            let u = self.params.kp * (targets[j] - obs[7 + j]) - self.params.kd * obs[21 + j];
            a[i] = u.clamp(-1.0, 1.0);
        }
        a
    }

    /// One control step: targets for (`heading`, `speed`) then PD actions.
    pub fn control(&mut self, heading: f64, speed: f64, obs: &[f64; OBS_DIM]) -> [f64; ACT_DIM] {
        let yaw = yaw_of(obs);
        let t = self.targets(heading, speed, yaw);
        self.actions(&t, obs)
    }
}

/// Torso yaw from an observation's quaternion (indices 3..7, w x y z).
pub fn yaw_of(obs: &[f64; OBS_DIM]) -> f64 {
    let (w, x, y, z) = (obs[3], obs[4], obs[5], obs[6]);
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}
