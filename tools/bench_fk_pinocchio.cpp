// pinocchio FK+Jacobian timing in C++, for tools/bench-fk (which compiles it
// against the headers and libraries of the `pin` wheel: pip install pin cmeel-eigen).
// The `pin` wheel ships no urdfdom headers, so the model is built here from
// the published Panda parameters (docs/reference.md section 3, the same numbers as
// assets/panda/panda.urdf): 7 revolute-z joints, a body frame per link, and the
// fixed frames panda_link8 (+0.107 z) and panda_hand (Rz(-pi/4)).
// Usage: bench_fk_pinocchio
// Prints `pinocchio_cpp fk_ns X` and `pinocchio_cpp fk_jacobian_ns Y` per
// configuration, on the same deterministic sweep as benches/fk.rs.
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/math.hpp>
#include <pinocchio/multibody.hpp>

int main() {
  const double pi = 3.14159265358979323846;
  const double xyz[7][3] = {{0, 0, 0.333}, {0, 0, 0}, {0, -0.316, 0}, {0.0825, 0, 0}, {-0.0825, 0.384, 0}, {0, 0, 0}, {0.088, 0, 0}};
  const double roll[7] = {0, -pi / 2, pi / 2, pi / 2, -pi / 2, pi / 2, pi / 2};
  const double lower[7] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
  const double upper[7] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
  pinocchio::Model model;
  model.addBodyFrame("panda_link0", 0, pinocchio::SE3::Identity(), 0);
  pinocchio::JointIndex parent = 0;
  for (int i = 0; i < 7; ++i) {
    pinocchio::SE3 placement(pinocchio::rpy::rpyToMatrix(roll[i], 0.0, 0.0), Eigen::Vector3d(xyz[i][0], xyz[i][1], xyz[i][2]));
    Eigen::VectorXd lo(1), hi(1), vmax(1), eff(1);
    lo << lower[i];
    hi << upper[i];
    vmax << 2.5;
    eff << 87;
    parent = model.addJoint(parent, pinocchio::JointModelRZ(), placement, "panda_joint" + std::to_string(i + 1), eff, vmax, lo, hi);
    model.addBodyFrame("panda_link" + std::to_string(i + 1), parent, pinocchio::SE3::Identity(), int(model.nframes - 1));
  }
  pinocchio::SE3 flange(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.107));
  model.addFrame(pinocchio::Frame("panda_link8", parent, model.nframes - 1, flange, pinocchio::BODY));
  pinocchio::SE3 hand(pinocchio::rpy::rpyToMatrix(0.0, 0.0, -pi / 4), Eigen::Vector3d(0, 0, 0.107));
  model.addFrame(pinocchio::Frame("panda_hand", parent, model.nframes - 1, hand, pinocchio::BODY));
  pinocchio::Data data(model);
  std::vector<int> arm;
  for (int i = 1; i <= 7; ++i) arm.push_back(model.joints[model.getJointId("panda_joint" + std::to_string(i))].idx_q());
  std::vector<Eigen::VectorXd> qs;
  for (int i = 0; i < 1024; ++i) {
    Eigen::VectorXd q = pinocchio::neutral(model);
    for (int k = 0; k < 7; ++k) {
      double t = double((i * 7 + k * 13) % 97) / 97.0;
      int iq = arm[k];
      q[iq] = model.lowerPositionLimit[iq] + t * (model.upperPositionLimit[iq] - model.lowerPositionLimit[iq]);
    }
    qs.push_back(q);
  }
  auto link8 = model.getFrameId("panda_link8");
  {
    // Check: q0 puts link8 at (0.5391, 0, 0.4465) in the root frame.
    Eigen::VectorXd q0(7);
    q0 << 0, 0, 0, -2.0, 0, 1.867502, 0;
    pinocchio::framesForwardKinematics(model, data, q0);
    std::fprintf(stderr, "pinocchio_cpp check link8 at q0: %.4f %.4f %.4f\n", data.oMf[link8].translation()[0], data.oMf[link8].translation()[1], data.oMf[link8].translation()[2]);
  }
  pinocchio::Data::Matrix6x J(6, model.nv);
  double sink = 0;
  auto bench = [&](bool jac) {
    double best = 1e30;
    for (int rep = 0; rep < 50; ++rep) {
      auto t0 = std::chrono::steady_clock::now();
      for (auto& q : qs) {
        pinocchio::forwardKinematics(model, data, q);
        pinocchio::updateFramePlacements(model, data);
        if (jac) {
          pinocchio::computeJointJacobians(model, data, q);
          J.setZero();
          pinocchio::getFrameJacobian(model, data, link8, pinocchio::LOCAL_WORLD_ALIGNED, J);
          sink += J(0, 0);
        }
        sink += data.oMf[link8].translation()[0];
      }
      double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / qs.size();
      if (dt < best) best = dt;
    }
    return best;
  };
  double fk = bench(false), fkj = bench(true);
  std::printf("pinocchio_cpp fk_ns %.1f\npinocchio_cpp fk_jacobian_ns %.1f\n", fk * 1e9, fkj * 1e9);
  if (sink == 12345.678) std::printf("%f\n", sink);
  return 0;
}
