// MuJoCo 2.2.2 as the peer engine of the spatial dynamics: loads a URDF text
// into MuJoCo with a free base, at full double precision.
//
// Why not simply mj_loadXML on the URDF (PLATFORM.md, URDF/MuJoCo paragraph)?
// - MuJoCo's URDF importer makes the root link a body WITHOUT a joint; a
//   `floating` joint from an added anchor link does become a free joint, but
//   MuJoCo 2.2.2 refuses it ("free joint can only be used on top level")
//   unless the anchor is fused into the world, i.e. fusestatic="true", which
//   also fuses every fixed-joint child into its parent (see the next point).
// - MuJoCo diagonalises every non-diagonal inertia (URDF ixy/ixz/iyz, and
//   the sums that fusestatic forms) with mju_eig3, a Jacobi iteration that
//   stops once the next rotation is below about 1.4e-6 rad (cos > 1 - 1e-12):
//   the inertia MuJoCo then uses is off by up to ~1e-6 relative
//   (8.6e-7 measured on 200 random bodies). That, not the XML printing, caps
//   the agreement at ~1e-6.
// - mj_saveLastXML prints 6 significant digits; libmujoco exports the
//   private switch _mjPRIVATE__set_xml_precision (MuJoCo's own tests use it)
//   that makes it print 17.
// So: (1) each <inertial> whose inertia has off-diagonal terms is rewritten
// into its principal axes (Eigen's solver, full precision; rpy and xyz
// printed with 17 digits), so mju_eig3 only sorts a diagonal; (2) the URDF
// gets <mujoco><compiler fusestatic="false" .../></mujoco> (fixed children
// stay separate jointless bodies: nothing is summed by MuJoCo); (3) the model
// is saved with 17 digits, <freejoint/> is added to the root body and the
// MJCF reloaded. Gravity 0; contact and joint limits disabled.
#pragma once

#include <mujoco/mujoco.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

// Exported by libmujoco (src/xml/xml_numeric_format.h, "increase precision for testing").
extern "C" void _mjPRIVATE__set_xml_precision(int precision);

namespace capture::test {

/// `urdf` without its <visual> and <collision> elements (MuJoCo's importer would open their meshes).
inline std::string without_geometry(std::string urdf) {
  for (const std::string tag : {"visual", "collision"}) {
    std::size_t at;
    while ((at = urdf.find("<" + tag)) != std::string::npos) {
      const std::size_t end = urdf.find("</" + tag + ">", at);
      if (end == std::string::npos) break;
      urdf.erase(at, end + tag.size() + 3 - at);
    }
  }
  return urdf;
}

namespace mjs_detail {

inline std::string fmt17(double x) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

/// Start of the next tag <name ...> at or after `from` (the name followed by
/// a space, '/' or '>': <inertia is not <inertial), or npos.
inline std::size_t find_tag(const std::string& s, const std::string& name, std::size_t from) {
  const std::string open = "<" + name;
  for (auto at = s.find(open, from); at != std::string::npos; at = s.find(open, at + 1)) {
    const std::size_t k = at + open.size();
    if (k < s.size() && (std::isspace(static_cast<unsigned char>(s[k])) || s[k] == '/' || s[k] == '>')) return at;
  }
  return std::string::npos;
}

/// The text of the tag starting at `at` ("<name ... >"), or "" if at is npos.
inline std::string tag_at(const std::string& s, std::size_t at) {
  if (at == std::string::npos) return "";
  const auto end = s.find('>', at);
  return end == std::string::npos ? "" : s.substr(at, end + 1 - at);
}

/// Attribute value of `name` in a tag's text (name="..." or name='...'), or "".
inline std::string attr(const std::string& tag, const std::string& name) {
  auto space = [&](std::size_t k) { return k < tag.size() && std::isspace(static_cast<unsigned char>(tag[k])); };
  for (auto at = tag.find(name); at != std::string::npos; at = tag.find(name, at + 1)) {
    if (at == 0 || !space(at - 1)) continue;
    std::size_t k = at + name.size();
    while (space(k)) ++k;
    if (k >= tag.size() || tag[k] != '=') continue;
    ++k;
    while (space(k)) ++k;
    if (k >= tag.size() || (tag[k] != '"' && tag[k] != '\'')) continue;
    const auto end = tag.find(tag[k], k + 1);
    return end == std::string::npos ? "" : tag.substr(k + 1, end - k - 1);
  }
  return "";
}

inline Eigen::Vector3d vec3(const std::string& s) {
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  std::istringstream in(s);
  for (int i = 0; i < 3 && in; ++i) in >> v[i];
  return v;
}

inline double num(const std::string& s) { return s.empty() ? 0.0 : std::stod(s); }

/// URDF rpy (fixed axes x, y, z): R = Rz(yaw) Ry(pitch) Rx(roll).
inline Eigen::Matrix3d rpy_to_R(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

inline Eigen::Vector3d R_to_rpy(const Eigen::Matrix3d& R) {
  return {std::atan2(R(2, 1), R(2, 2)), std::atan2(-R(2, 0), std::hypot(R(2, 1), R(2, 2))), std::atan2(R(1, 0), R(0, 0))};
}

inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::filesystem::path temp_path(const char* ext) {
  static std::atomic<int> counter{0};
  return std::filesystem::temp_directory_path() /
         ("capture_mjs_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + ext);
}

}  // namespace mjs_detail

/// Rewrites every <inertial> block whose <inertia> has a non-zero off-diagonal
/// term into its principal axes: same mass, same centre of mass, the same
/// inertia tensor, now diagonal in a rotated inertial frame (printed with 17
/// digits). Of the 24 proper orderings of the eigenvectors, the one farthest
/// from the rpy singularity (pitch = +-90 deg) is used.
inline std::string principal_inertial_block(const std::string& block) {
  using namespace mjs_detail;
  const std::string inertia = tag_at(block, find_tag(block, "inertia", 0));
  const std::string mass = tag_at(block, find_tag(block, "mass", 0));
  if (inertia.empty() || mass.empty()) return block;
  const double ixy = num(attr(inertia, "ixy")), ixz = num(attr(inertia, "ixz")), iyz = num(attr(inertia, "iyz"));
  if (ixy == 0.0 && ixz == 0.0 && iyz == 0.0) return block;
  Eigen::Matrix3d I;
  I << num(attr(inertia, "ixx")), ixy, ixz, ixy, num(attr(inertia, "iyy")), iyz, ixz, iyz, num(attr(inertia, "izz"));
  const std::string origin = tag_at(block, find_tag(block, "origin", 0));
  const Eigen::Vector3d xyz = vec3(attr(origin, "xyz")), rpy = vec3(attr(origin, "rpy"));
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I);
  const Eigen::Matrix3d R0 = rpy_to_R(rpy);
  Eigen::Matrix3d best_Q = es.eigenvectors();
  Eigen::Vector3d best_l = es.eigenvalues();
  double best = 2.0;
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& p : perms)
    for (int s = 0; s < 8; ++s) {
      Eigen::Matrix3d Q;
      Eigen::Vector3d l;
      for (int k = 0; k < 3; ++k) {
        Q.col(k) = es.eigenvectors().col(p[k]) * (((s >> k) & 1) ? -1.0 : 1.0);
        l[k] = es.eigenvalues()[p[k]];
      }
      if (Q.determinant() < 0) continue;
      const double sing = std::abs((R0 * Q)(2, 0));
      if (sing < best) best = sing, best_Q = Q, best_l = l;
    }
  const Eigen::Vector3d rpy_new = R_to_rpy(R0 * best_Q);
  return "<inertial><origin xyz=\"" + fmt17(xyz[0]) + " " + fmt17(xyz[1]) + " " + fmt17(xyz[2]) + "\" rpy=\"" +
         fmt17(rpy_new[0]) + " " + fmt17(rpy_new[1]) + " " + fmt17(rpy_new[2]) + "\"/>" + mass + "<inertia ixx=\"" +
         fmt17(best_l[0]) + "\" iyy=\"" + fmt17(best_l[1]) + "\" izz=\"" + fmt17(best_l[2]) +
         "\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial>";
}

/// urdf with every <inertial> block put through principal_inertial_block.
inline std::string urdf_principal_inertia(const std::string& urdf) {
  using namespace mjs_detail;
  std::string out;
  std::size_t pos = 0;
  for (;;) {
    const auto a = find_tag(urdf, "inertial", pos);
    const auto close = a == std::string::npos ? a : urdf.find("</inertial>", a);
    if (close == std::string::npos) break;
    const auto b = close + std::string("</inertial>").size();
    out.append(urdf, pos, a - pos);
    out += principal_inertial_block(urdf.substr(a, b - a));
    pos = b;
  }
  out.append(urdf, pos, std::string::npos);
  return out;
}

/// An mjModel with a free base loaded from URDF text (see the file comment).
/// `principal_axes` false feeds MuJoCo the inertias as written (to measure
/// mju_eig3's precision). Throws with MuJoCo's message on failure.
inline mjModel* load_mujoco_free_base(const std::string& urdf, bool principal_axes = true) {
  using namespace mjs_detail;
  std::string text = principal_axes ? urdf_principal_inertia(urdf) : urdf;
  // The <mujoco> element, first child of <robot>.
  const auto robot = find_tag(text, "robot", 0);
  const auto robot_end = robot == std::string::npos ? robot : text.find('>', robot);
  if (robot_end == std::string::npos) throw std::runtime_error("mujoco: no <robot> element");
  text.insert(robot_end + 1,
              "<mujoco><compiler fusestatic=\"false\" discardvisual=\"true\" balanceinertia=\"false\" "
              "inertiafromgeom=\"false\" strippath=\"true\"/></mujoco>");
  const auto urdf_path = temp_path(".urdf"), xml_path = temp_path(".xml");
  { std::ofstream(urdf_path, std::ios::binary) << text; }
  char err[1000] = "";
  mjModel* m0 = mj_loadXML(urdf_path.c_str(), nullptr, err, sizeof err);
  std::filesystem::remove(urdf_path);
  if (!m0) throw std::runtime_error(std::string("mujoco (urdf): ") + err);
  _mjPRIVATE__set_xml_precision(17);
  const int saved = mj_saveLastXML(xml_path.c_str(), m0, err, sizeof err);
  _mjPRIVATE__set_xml_precision(6);
  mj_deleteModel(m0);
  if (!saved) throw std::runtime_error(std::string("mujoco (save): ") + err);
  std::string xml = read_file(xml_path);
  // Saved MJCF: the compiler keeps no inertiafromgeom; without it a jointless
  // link with a collision geom and no <inertial> would gain the geom's mass.
  const auto comp = xml.find("<compiler");
  if (comp == std::string::npos) throw std::runtime_error("mujoco: saved XML has no <compiler>");
  xml.insert(comp + 9, " inertiafromgeom=\"false\"");
  // The root body (first body of the world body) gets the free joint.
  const auto wb = xml.find("<worldbody>");
  const auto rb = wb == std::string::npos ? wb : xml.find("<body", wb);
  if (rb == std::string::npos) throw std::runtime_error("mujoco: saved XML has no root body");
  const auto close = xml.find('>', rb);
  if (xml[close - 1] == '/') {
    xml.replace(close - 1, 2, "><freejoint name=\"capture_free_base\"/></body>");
  } else {
    xml.insert(close + 1, "<freejoint name=\"capture_free_base\"/>");
  }
  { std::ofstream(xml_path, std::ios::binary) << xml; }
  mjModel* m = mj_loadXML(xml_path.c_str(), nullptr, err, sizeof err);
  std::filesystem::remove(xml_path);
  if (!m) throw std::runtime_error(std::string("mujoco (mjcf): ") + err);
  mju_zero3(m->opt.gravity);
  m->opt.disableflags |= mjDSBL_LIMIT | mjDSBL_CONTACT | mjDSBL_GRAVITY;
  return m;
}

}  // namespace capture::test
