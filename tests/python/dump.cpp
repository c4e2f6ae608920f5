// capture_py_dump: the C++ side of tests/python/test_core.py's bit-for-bit checks. Evaluates H, c, J*, b
// and the momentum with the core directly (no scenario layer, no bindings) and prints them in hexfloat.
//
//   capture_py_dump planar              (the reference robot, core/planar/model.h)
//   capture_py_dump urdf FILE EE_LINK   (position task at EE_LINK's origin)
// stdin: q (nq values) then v (nv values), any strtod form (the test writes float.hex()).
// stdout: lines "H ..." (row-major), "c ...", "J ..." (row-major), "b ...", "P ..." (linear), "L ..." (angular).
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "core/planar/dynamics.h"
#include "core/planar/kinematics.h"
#include "core/spatial/jacobian.h"
#include "urdf/urdf_loader.h"

namespace {

std::vector<double> read_values(std::size_t count) {
  std::vector<double> v;
  std::string tok;
  while (v.size() < count && std::cin >> tok) v.push_back(std::strtod(tok.c_str(), nullptr));
  if (v.size() != count) {
    std::fprintf(stderr, "capture_py_dump: expected %zu values on stdin\n", count);
    std::exit(1);
  }
  return v;
}

template <class M>
void print(const char* name, const M& m) {  // row-major
  std::printf("%s", name);
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) std::printf(" %a", m(i, j));
  std::printf("\n");
}

}  // namespace


int main(int argc, char** argv) {
  using namespace capture;
  const std::string kind = argc > 1 ? argv[1] : "";
  if (kind == "planar") {
    const Model model = reference_robot();
    Workspace ws = make_workspace(model);
    const auto q = read_values(model.nv()), v = read_values(model.nv());
    VecX pos(model.nv()), vel(model.nv());
    for (int i = 0; i < model.nv(); ++i) pos[i] = q[i], vel[i] = v[i];
    forward_kinematics(model, ws, pos, vel);
    compute_dynamics(model, ws);
    generalized_jacobian(model, ws);
    const Momentum m = momentum(ws);
    // H at v = 0 as the bindings' mass_matrix (H does not depend on v: checked equal too).
    print("H", ws.H);
    print("c", ws.c);
    print("J", ws.J_star);
    print("b", ws.b_star);
    print("P", m.linear);
    std::printf("L %a\n", m.angular_world);
    return 0;
  }
  if (kind == "urdf" && argc == 4) {
    std::ifstream f(argv[2]);
    std::stringstream ss;
    ss << f.rdbuf();
    spatial::SpatialModel model;
    std::vector<urdf_io::UrdfError> errors;
    if (!urdf_io::load_urdf(ss.str(), model, errors)) {
      std::fprintf(stderr, "capture_py_dump: %s\n", errors.front().to_string().c_str());
      return 1;
    }
    spatial::SpatialWorkspace ws(model);
    const auto q = read_values(model.nq()), v = read_values(model.nv());
    spatial::VecQ qq(model.nq());
    spatial::VecV vv(model.nv());
    for (int i = 0; i < model.nq(); ++i) qq[i] = q[i];
    for (int i = 0; i < model.nv(); ++i) vv[i] = v[i];
    spatial::mass_matrix(model, qq, ws);
    print("H", ws.H);
    spatial::bias_forces(model, qq, vv, ws);
    print("c", ws.c);
    spatial::EndEffectorFrame ee;
    ee.frame = model.find_frame(argv[3]);
    if (ee.frame < 0) return 1;
    IkProblem p;
    spatial::EndEffectorState es;
    spatial::generalized_jacobian(model, qq, vv, ee, spatial::TaskKind::kPosition, spatial::ReactionAxes::kXYZ, 1.0, ws,
                                  p, es);
    print("J", p.J);
    print("b", p.b);
    const spatial::Momentum m = spatial::momentum(model, qq, vv, ws);
    print("P", m.linear);
    print("L", m.angular);
    return 0;
  }
  std::fprintf(stderr, "usage: capture_py_dump planar | urdf FILE EE_LINK\n");
  return 1;
}
