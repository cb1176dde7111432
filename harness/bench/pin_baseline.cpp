// pin_baseline: the sc_nullspace law computed numerically with Pinocchio + Eigen, the
// baseline of `sc-teleop bench`.
//
//   sct_pin_bench MODEL INPUTS REPEATS MIN_MS [--dump OUT]
//
// MODEL: the robot as text written by codegen/bench.py (SpaceDyn notation, see
// read_model). INPUTS: rows of 19 float64, the inputs of sc_nullspace (quat w x y z,
// phi 1..7, S 1..6, ell, eps). The model is built exactly as
// tests/test_pinocchio_crosscheck.py's pinocchio_model(): a free flyer whose frame is
// the base centroid frame, RZ joints placed at c0 / cc_next - cc_own with rotation
// Rx Ry Rz(Qi), link inertias at -cc_own, an end-effector frame at ce - cc_own_n.
//
// Per call, from (quat, phi, S, l, eps) to phidot, the law of symbolic/MATH.md section 5:
//   computeCentroidalMap (forward kinematics, com, Ag, the world joint Jacobians), the
//   end-effector frame Jacobian (LOCAL_WORLD_ALIGNED) from those; converted to momentum
//   about the base centroid and [v0; w0] coordinates:
//     H_b = T Ag_b D^T, H_bphi = T Ag_phi, J_b = Jf_b D^T, J_m = Jf_phi (T = [E 0; S(r_0g) E]),
//   J = J_m - J_b H_b^{-1} H_bphi (Eigen PartialPivLU), A = J J^T,
//   adj(A) = det(A) A^{-1} (PartialPivLU), n_k = (-1)^(k+1) det(J without column k) (7
//   Eigen determinants), Ht_wphi = angular rows of Ag_phi, c = Ht_wphi n,
//   sbar = 1/max(c^T c, eps), x = J^T adj(A) S, phidot = l (x - sbar n (c^T Ht_wphi x)).
//
// Output: "pinocchio <calls> <ns/call repeat 1> ..." and, timed interleaved with it in
// the same process, "sc_nullspace_direct <calls> <ns...>", the generated
// sct_d_sc_nullspace called directly (from ours_sc_nullspace.c, built with the same flags),
// and "pinocchio_rigid_body <calls> <ns...>", the Pinocchio calls alone (centroidal map
// and frame Jacobian, the part of the baseline before the law's Eigen algebra). --dump OUT writes Pinocchio's phidot (7 float64 per
// row) before timing, for the check against the generated C and the numpy reference.
#include "bench_common.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/centroidal.hpp"
#include "pinocchio/algorithm/frames.hpp"

// ours_sc_nullspace.c: the generated sct_d_sc_nullspace on one input row
extern "C" void sctb_ours_sc_nullspace(const double *x, double *phidot);

namespace {

constexpr int N = 7;  // sc_nullspace needs the 6 x 7 Jacobian (one degree of redundancy)
constexpr int IN = 4 + N + 6 + 1 + 1;

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat6N = Eigen::Matrix<double, 6, N>;
using Mat3N = Eigen::Matrix<double, 3, N>;
using Mat6Nm1 = Eigen::Matrix<double, 6, N - 1>;
using VecN = Eigen::Matrix<double, N, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

Mat3 rot(int axis, double t) {
  const double c = std::cos(t), s = std::sin(t);
  Mat3 R;
  if (axis == 0) R << 1, 0, 0, 0, c, -s, 0, s, c;
  else if (axis == 1) R << c, 0, s, 0, 1, 0, -s, 0, c;
  else R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

Mat3 rpy(const Vec3 &Q) { return rot(0, Q[0]) * rot(1, Q[1]) * rot(2, Q[2]); }  // SpaceDyn

Mat3 skew(const Vec3 &v) {
  Mat3 S;
  S << 0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0;
  return S;
}

struct Reader {
  std::istringstream in;
  explicit Reader(const std::string &path) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error("cannot open " + path);
    std::string line, text;
    while (std::getline(f, line))
      if (line.empty() || line[0] != '#') text += line + "\n";
    in.str(text);
  }
  void expect(const char *label) {
    std::string tok;
    if (!(in >> tok) || tok != label) throw std::runtime_error(std::string("model file: expected ") + label);
  }
  double num() {
    double x;
    if (!(in >> x)) throw std::runtime_error("model file: expected a number");
    return x;
  }
  Vec3 vec3() { Vec3 v; for (int i = 0; i < 3; ++i) v[i] = num(); return v; }
  Mat3 mat3() { Mat3 M; for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) M(i, j) = num(); return M; }
};

// The robot as a Pinocchio model; returns the end-effector frame id.
pinocchio::FrameIndex read_model(const std::string &path, pinocchio::Model &pm) {
  using namespace pinocchio;
  Reader r(path);
  r.expect("n");
  const int n = (int)r.num();
  if (n != N) throw std::runtime_error("the baseline is the 7-joint sc_nullspace law; model has n != 7");
  r.expect("m0"); const double m0 = r.num();
  r.expect("I0"); const Mat3 I0 = r.mat3();
  r.expect("c0"); Vec3 offset = r.vec3();
  JointIndex parent = pm.addJoint(0, JointModelFreeFlyer(), SE3::Identity(), "base");
  pm.appendBodyToJoint(parent, Inertia(m0, Vec3::Zero(), I0), SE3::Identity());
  Vec3 cc_own_last = Vec3::Zero();
  for (int i = 1; i <= n; ++i) {
    r.expect("link");
    const double mass = r.num();
    const Mat3 I = r.mat3();
    const Vec3 cc_own = r.vec3(), cc_next = r.vec3(), Qi = r.vec3();
    JointIndex jid = pm.addJoint(parent, JointModelRZ(), SE3(rpy(Qi), offset), "joint" + std::to_string(i));
    pm.appendBodyToJoint(jid, Inertia(mass, -cc_own, I), SE3::Identity());
    offset = cc_next - cc_own;  // cc_next is unused (zeros) on the last link
    cc_own_last = cc_own;
    parent = jid;
  }
  r.expect("ce"); const Vec3 ce = r.vec3();
  r.expect("Qe"); const Vec3 Qe = r.vec3();
  return pm.addFrame(Frame("end_effector", parent, SE3(rpy(Qe), ce - cc_own_last), FrameType::OP_FRAME));
}

struct Law {
  const pinocchio::Model &pm;
  pinocchio::Data pd;
  pinocchio::FrameIndex fid;
  Eigen::VectorXd q;
  pinocchio::Data::Matrix6x Jf;

  Law(const pinocchio::Model &m, pinocchio::FrameIndex f)
      : pm(m), pd(m), fid(f), q(Eigen::VectorXd::Zero(m.nq)), Jf(pinocchio::Data::Matrix6x::Zero(6, m.nv)) {}

  // Pinocchio's part: centroidal map and end-effector frame Jacobian of one input row.
  const pinocchio::Data::Matrix6x &rigid_body(const double *x) {
    using namespace pinocchio;
    Eigen::Map<const Eigen::Vector4d> quat(x);
    const Eigen::Vector4d qn = quat / quat.norm();
    q[3] = qn[1]; q[4] = qn[2]; q[5] = qn[3]; q[6] = qn[0];  // Pinocchio: [r_0; x y z w; phi]
    for (int i = 0; i < N; ++i) q[7 + i] = x[4 + i];
    const Data::Matrix6x &Ag = computeCentroidalMap(pm, pd, q);  // also fills pd.J, pd.oMi
    getFrameJacobian(pm, pd, fid, LOCAL_WORLD_ALIGNED, Jf);
    return Ag;
  }

  // x: one input row (quat w x y z, phi, S, ell, eps); writes phidot[7].
  void operator()(const double *x, double *phidot) {
    using namespace pinocchio;
    const Data::Matrix6x &Ag = rigid_body(x);
    Eigen::Map<const Vec6> S(x + 4 + N);
    const double ell = x[10 + N], eps = x[11 + N];

    const Mat3 R0T = pd.oMi[1].rotation().transpose();
    const Mat3 Sg = skew(pd.com[0] - pd.oMi[1].translation());  // S(r_0g)
    Mat6 H_b;
    H_b.leftCols<3>() = Ag.leftCols<3>() * R0T;
    H_b.rightCols<3>() = Ag.middleCols<3>(3) * R0T;
    H_b.bottomRows<3>() += Sg * H_b.topRows<3>();
    Mat6N H_bphi = Ag.rightCols<N>();
    const Mat3N Ht_wphi = H_bphi.bottomRows<3>();  // angular momentum about the system centroid
    H_bphi.bottomRows<3>() += Sg * H_bphi.topRows<3>();
    Mat6 J_b;
    J_b.leftCols<3>() = Jf.leftCols<3>() * R0T;
    J_b.rightCols<3>() = Jf.middleCols<3>(3) * R0T;
    const Mat6N J = Jf.rightCols<N>() - J_b * H_b.partialPivLu().solve(H_bphi);

    const Mat6 A = J * J.transpose();
    const Eigen::PartialPivLU<Mat6> lu(A);
    const Mat6 adjA = lu.determinant() * lu.inverse();
    VecN n;
    for (int k = 0; k < N; ++k) {
      Mat6Nm1 Jk;
      Jk << J.leftCols(k), J.rightCols(N - 1 - k);
      n[k] = ((k % 2) ? -1.0 : 1.0) * Jk.determinant();
    }
    const Vec3 c = Ht_wphi * n;
    const double sbar = 1.0 / std::max(c.dot(c), eps);
    const VecN xsc = J.transpose() * (adjA * S);
    const VecN out = ell * (xsc - (sbar * c.dot(Ht_wphi * xsc)) * n);
    for (int i = 0; i < N; ++i) phidot[i] = out[i];
  }
};

double sink;

template <class F>
double timed(F &&f, const double *in, long rows, long calls) {
  double phidot[N], acc = 0.0;
  long k = 0;
  const double t0 = sctb_now_ns();
  for (long i = 0; i < calls; ++i) {
    f(in + k * IN, phidot);
    acc += phidot[0];
    if (++k == rows) k = 0;
  }
  const double dt = sctb_now_ns() - t0;
  sink += acc;
  return dt / (double)calls;
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 5 && !(argc == 7 && std::strcmp(argv[5], "--dump") == 0)) {
    std::fprintf(stderr, "usage: sct_pin_bench MODEL INPUTS REPEATS MIN_MS [--dump OUT]\n");
    return 2;
  }
  try {
    pinocchio::Model pm;
    const pinocchio::FrameIndex fid = read_model(argv[1], pm);
    double *in = nullptr;
    const long rows = sctb_read_rows(argv[2], IN, &in);
    if (rows == 0) return 2;
    const int repeats = std::atoi(argv[3]);
    const double min_ms = std::atof(argv[4]);
    if (repeats < 1) throw std::runtime_error("REPEATS must be >= 1");
    Law law(pm, fid);
    auto ours = [](const double *x, double *phidot) { sctb_ours_sc_nullspace(x, phidot); };
    if (argc == 7) {
      std::FILE *f = std::fopen(argv[6], "wb");
      if (!f) throw std::runtime_error(std::string("cannot write ") + argv[6]);
      double phidot[N];
      for (long r = 0; r < rows; ++r) {
        law(in + r * IN, phidot);
        std::fwrite(phidot, sizeof(double), N, f);
      }
      std::fclose(f);
    }
    // warm-up passes size the repeats
    const long calls_pin = sctb_calls_per_repeat(timed(law, in, rows, rows) * (double)rows, rows, min_ms);
    const long calls_ours = sctb_calls_per_repeat(timed(ours, in, rows, rows) * (double)rows, rows, min_ms);
    auto rigid = [&law](const double *x, double *phidot) {
      const pinocchio::Data::Matrix6x &Ag = law.rigid_body(x);
      phidot[0] = Ag(3, 6) + law.Jf(0, 6);
    };
    const long calls_rigid = sctb_calls_per_repeat(timed(rigid, in, rows, rows) * (double)rows, rows, min_ms);
    std::vector<double> t_pin(repeats), t_ours(repeats), t_rigid(repeats);
    for (int r = 0; r < repeats; ++r) {
      t_pin[r] = timed(law, in, rows, calls_pin);
      t_ours[r] = timed(ours, in, rows, calls_ours);
      t_rigid[r] = timed(rigid, in, rows, calls_rigid);
    }
    auto print = [](const char *name, long calls, const std::vector<double> &t) {
      std::printf("%s %ld", name, calls);
      for (double x : t) std::printf(" %.3f", x);
      std::printf("\n");
    };
    print("pinocchio", calls_pin, t_pin);
    print("sc_nullspace_direct", calls_ours, t_ours);
    print("pinocchio_rigid_body", calls_rigid, t_rigid);
    std::printf("# sink %.17g\n", sink);
    std::free(in);
  } catch (const std::exception &e) {
    std::fprintf(stderr, "sct_pin_bench: %s\n", e.what());
    return 2;
  }
  return 0;
}
