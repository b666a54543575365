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
//! pressed down while its hip sweeps backward; in the swing half the ankle
//! lifts (towards the 30 deg limit) while the hip swings forward. The ankle
//! profile of leg `i` runs on the shifted phase `psi_i = phi_i +
//! ankle_phase`: `|ankle_i| = base - s (lift max(0, -sin psi_i) - push
//! max(0, sin psi_i))` with `s` the activity (the larger of the speed and
//! the yaw command), so stance presses the foot `push` further down.
//! A joint-space PD turns the targets into the 8 actions (clamped to [-1, 1]);
//! its gains blend from the walking `kp`, `kd` at full activity to the
//! standing `stand_kp`, `stand_kd` at rest, so the ant stands firmly at a goal.

use super::ant::{ACT_DIM, ACTUATOR_ORDER, ANKLE_SIGN, CONTROL_DT, LEG_SIGNS, OBS_DIM};

/// Gait parameters.
///
/// The eight walking parameters (frequency, hip amplitude, ankle base,
/// lift, push and phase, kp, kd) are the best point of a CMA-ES search of
/// this gait in the rapier simulation (the `cmaes` crate) that maximised the
/// open-floor speed along the axes without a fall; the example
/// `antmaze_tune_gait` runs the search again, with the route objective
/// described there, starting from these values. The standing gains are the
/// earlier walking gains (a firm stand), the yaw loop is unchanged. Measured
/// with `tools/bench-antmaze` (release build): 3.0-3.07 m/s on open floor in
/// the four axis directions (steps 100..400), 3.0 m/s cruise in the 20 m
/// corridor (3,1) -> (3,6) and 2.56 m/s from a standing start to the stop,
/// 2.17 m/s mean over twelve 12-move routes with 4.6 turns each; a +x -> +y
/// command change at full speed overshoots 2.0 m along +x on open floor (the
/// turning radius), which is why the follower brakes and cuts corners.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitParams {
    /// Stepping frequency (Hz) (default: 1.797).
    pub frequency: f64,
    /// Hip sweep amplitude at full speed (rad) (default: 0.477).
    pub hip_amplitude: f64,
    /// Stance ankle angle magnitude (rad) (default: 0.587).
    pub ankle_base: f64,
    /// Ankle lift in swing (rad, subtracted from the base) (default: 0.179).
    pub ankle_lift: f64,
    /// Extra ankle press in stance (rad, added to the base) (default: 0.064).
    pub ankle_push: f64,
    /// Phase lead of the ankle profile over the hip sweep (rad) (default: -0.22).
    pub ankle_phase: f64,
    /// PD stiffness while walking (action per rad) (default: 0.5).
    pub kp: f64,
    /// PD damping while walking (action per rad/s) (default: 0.0).
    pub kd: f64,
    /// PD stiffness at rest (action per rad) (default: 4.0).
    pub stand_kp: f64,
    /// PD damping at rest (action per rad/s) (default: 0.15).
    pub stand_kd: f64,
    /// Yaw-rate command per rad of yaw error (default: 2.0).
    pub yaw_gain: f64,
    /// Weight of the yaw-rate command in the hip amplitudes (default: 0.5).
    pub turn_weight: f64,
}

impl Default for GaitParams {
    fn default() -> Self {
        GaitParams {
            frequency: 1.797,
            hip_amplitude: 0.477,
            ankle_base: 0.587,
            ankle_lift: 0.179,
            ankle_push: 0.064,
            ankle_phase: -0.22,
            kp: 0.5,
            kd: 0.0,
            stand_kp: 4.0,
            stand_kd: 0.15,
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
    activity: f64,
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
            activity: 0.0,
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
        self.activity = activity;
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
            let psi = phi + p.ankle_phase;
            let swing = (-psi.sin()).max(0.0);
            let stance = psi.sin().max(0.0);
            q[2 * leg] = amp * phi.cos();
            q[2 * leg + 1] = ANKLE_SIGN[leg]
                * (p.ankle_base - activity * (p.ankle_lift * swing - p.ankle_push * stance));
        }
        self.phase =
            (self.phase + std::f64::consts::TAU * p.frequency * CONTROL_DT) % std::f64::consts::TAU;
        q
    }

    /// The PD gains `(kp, kd)` at the activity of the last [`Gait::targets`]
    /// call: the walking gains at activity 1, the standing gains at 0,
    /// linear in between.
    pub fn gains(&self) -> (f64, f64) {
        let p = &self.params;
        let s = self.activity;
        (
            s * p.kp + (1.0 - s) * p.stand_kp,
            s * p.kd + (1.0 - s) * p.stand_kd,
        )
    }

    /// PD actions ([`ACTUATOR_ORDER`], clamped to [-1, 1]) tracking `targets`
    /// from observation `obs` (joint angles at 7..15, velocities at 21..29)
    /// with the [`Gait::gains`] of the current activity.
    pub fn actions(&self, targets: &[f64; ACT_DIM], obs: &[f64; OBS_DIM]) -> [f64; ACT_DIM] {
        let (kp, kd) = self.gains();
        let mut a = [0.0; ACT_DIM];
        for (i, &j) in ACTUATOR_ORDER.iter().enumerate() {
            let u = kp * (targets[j] - obs[7 + j]) - kd * obs[21 + j];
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
