// URDF text -> SpatialModel (rules: docs/spatial.md, "URDF conventions").
//
// Pipeline:
//  1. size and NUL checks (the text is handed to C string parsers);
//  2. a strict XML pre-scan bounding the element nesting depth: Debian's
//     urdfdom 3.0.1 parses with TinyXML 1, which recurses once per nesting
//     level with no limit of its own (a 1 MiB "<a><a><a>..." would overflow
//     the stack). The scan accepts a strict subset of XML, on which TinyXML
//     tokenises exactly as the scan does, so the depth it measures is
//     TinyXML's recursion depth;
//     then no '%' in any name, value or text (urdfdom's messages use them as
//     a printf format);
//  3. TinyXML parse of our own, for the document order of the joints
//     (urdfdom keeps joints in a std::map, so a link's child_joints come in
//     the alphabetical order of the joint names, not the document's);
//     then a <limit> added to revolute/prismatic joints without one
//     (urdfdom refuses them; the field writes them: loaded as unlimited);
//  4. urdf::parseURDF with console_bridge's messages captured;
//  5. our own checks and the tree walk (iterative: a 1 MiB chain has ~10^4
//     links), fixed joints merged exactly (mimic joints locked at their
//     offset), optionally onto a mount; what was assumed goes to the
//     warnings (docs/robots.md).
#include "urdf/urdf_loader.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <console_bridge/console.h>
#include <map>
#include <memory>
#include <mutex>
#include <string_view>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include "text/utf8.h"

namespace capture::urdf_io {

namespace {

using spatial::BodyInertia;
using spatial::Matrix3d;
using spatial::Placement;
using spatial::Vector3d;

/// Deepest element nesting accepted (a URDF needs 4; Gazebo extensions ~8).
constexpr int kMaxXmlDepth = 100;
/// Most attributes on one element (a URDF element has at most 6). TinyXML
/// checks each new attribute against the element's earlier ones, a linear
/// search: 20000 attributes on one element take 12 s, a 1 MiB document of
/// them would take minutes.
constexpr int kMaxXmlAttributes = 64;
/// Errors listed at most (then one "more errors" line).
constexpr std::size_t kMaxErrors = 100;
/// Relative tolerance of the inertia checks: positive definite means
/// lambda_min > kPdTol * lambda_max; the triangle inequality is
/// lambda_1 + lambda_2 >= lambda_3 * (1 - kTriangleTol), so that an exact
/// boundary case (a flat plate, lambda_1 + lambda_2 = lambda_3) survives the
/// round-off of the eigen-decomposition. A thin rod (lambda_1 = 0) is not
/// positive definite and is rejected.
constexpr double kPdTol = 1e-12;
constexpr double kTriangleTol = 1e-9;
/// A joint axis shorter than this is "zero".
constexpr double kMinAxisNorm = 1e-12;

class Errors {
 public:
  explicit Errors(std::vector<UrdfError>& out) : out_(out) {}
  void add(std::string element, std::string rule) {
    if (out_.size() < kMaxErrors) {
      out_.push_back({std::move(element), std::move(rule)});
    } else if (out_.size() == kMaxErrors) {
      out_.push_back({"robot", "more errors not listed (at most " + std::to_string(kMaxErrors) + ")"});
    }
  }
  bool any() const { return !out_.empty(); }

 private:
  std::vector<UrdfError>& out_;
};

std::string link_el(const std::string& name) { return "link '" + name + "'"; }
/// Shortest text that reads back as the same double.
std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  for (int prec = 1; prec <= 17; ++prec) {
    char b[32];
    std::snprintf(b, sizeof b, "%.*g", prec, x);
    if (std::strtod(b, nullptr) == x) return b;
  }
  return buf;
}
std::string joint_el(const std::string& name) { return "joint '" + name + "'"; }

// ---------------------------------------------------------------------------
// 2. Strict XML pre-scan.

bool is_ws(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
bool is_name_start(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
bool is_name_char(char c) {
  return is_name_start(c) || (c >= '0' && c <= '9') || c == '-' || c == '.' || c == ':';
}

/// Returns "" if `s` is in the accepted subset and nests at most kMaxXmlDepth
/// elements, else why not. The subset: elements with ASCII names and quoted
/// attributes, text, comments, CDATA, the XML declaration and processing
/// instructions; no DOCTYPE, no unquoted attribute, no '<' that does not
/// start one of those. Where TinyXML reads such a document differently from
/// this scan, it does so by failing (and stopping), never by recursing deeper.
std::string prescan_xml(std::string_view s) {
  const std::size_t n = s.size();
  std::size_t i = 0;
  if (s.substr(0, 3) == "\xEF\xBB\xBF") i = 3;  // UTF-8 byte order mark
  std::vector<std::string_view> open;            // names of the open elements
  auto at = [&](std::size_t k) -> char { return k < n ? s[k] : '\0'; };
  auto where = [](std::size_t k) { return " (byte " + std::to_string(k) + ")"; };
  auto skip_ws = [&](std::size_t k) {
    while (k < n && is_ws(s[k])) ++k;
    return k;
  };
  // Reads Name ws* '=' ws* quoted value from k; returns the index after it or npos.
  auto read_attribute = [&](std::size_t k) -> std::size_t {
    if (!is_name_start(at(k))) return std::string_view::npos;
    while (is_name_char(at(k))) ++k;
    k = skip_ws(k);
    if (at(k) != '=') return std::string_view::npos;
    k = skip_ws(k + 1);
    const char q = at(k);
    if (q != '"' && q != '\'') return std::string_view::npos;
    const std::size_t close = s.find(q, k + 1);
    return close == std::string_view::npos ? close : close + 1;
  };
  while (i < n) {
    if (s[i] != '<') {  // text (TinyXML reads text up to the next '<')
      ++i;
      continue;
    }
    const std::string_view rest = s.substr(i);
    if (rest.starts_with("<!--")) {
      const std::size_t e = s.find("-->", i + 4);
      if (e == std::string_view::npos) return "unterminated comment" + where(i);
      i = e + 3;
    } else if (rest.starts_with("<![CDATA[")) {
      const std::size_t e = s.find("]]>", i + 9);
      if (e == std::string_view::npos) return "unterminated CDATA section" + where(i);
      i = e + 3;
    } else if (rest.starts_with("<!")) {
      return "DOCTYPE and other '<!' declarations are not supported" + where(i);
    } else if (rest.starts_with("<?")) {
      // TinyXML: "<?xml" (any case) is a declaration whose version, encoding
      // and standalone values are read as quoted attributes; any other "<?"
      // ends at the first '>'. Accepted here: "<?" ... "?>" with no '>' nor
      // '&' inside, and, for "<?xml", attributes of the form name="value".
      const std::size_t e = s.find('>', i + 2);
      if (e == std::string_view::npos || s[e - 1] != '?' || e < i + 3) {
        return "processing instruction not closed by '?>'" + where(i);
      }
      const std::string_view body = s.substr(i + 2, e - 1 - (i + 2));
      if (body.find('&') != std::string_view::npos) return "'&' in a processing instruction" + where(i);
      std::string head(body.substr(0, std::min<std::size_t>(3, body.size())));
      std::transform(head.begin(), head.end(), head.begin(), [](unsigned char c) { return std::tolower(c); });
      if (head == "xml") {
        std::size_t k = i + 5;
        while (is_name_char(at(k))) ++k;  // "<?xml-stylesheet" is a declaration to TinyXML too
        for (int attributes = 0;; ++attributes) {
          const std::size_t k0 = k;
          k = skip_ws(k);
          if (k == e - 1) break;
          if (k == k0 || attributes >= kMaxXmlAttributes) return "malformed XML declaration" + where(i);
          k = read_attribute(k);
          if (k == std::string_view::npos || k > e - 1) return "malformed XML declaration" + where(i);
        }
      } else if (body.find_first_of("\"'") != std::string_view::npos) {
        return "quotes in a processing instruction" + where(i);
      }
      i = e + 1;
    } else if (rest.starts_with("</")) {
      std::size_t k = i + 2;
      const std::size_t name0 = k;
      while (is_name_char(at(k))) ++k;
      const std::string_view name = s.substr(name0, k - name0);
      k = skip_ws(k);
      if (open.empty() || name != open.back() || at(k) != '>') {
        return "end tag '</" + std::string(name.substr(0, 64)) + ">' does not close the open element" + where(i);
      }
      open.pop_back();
      i = k + 1;
    } else if (is_name_start(at(i + 1))) {
      std::size_t k = i + 1;
      while (is_name_char(at(k))) ++k;
      const std::string_view name = s.substr(i + 1, k - i - 1);
      if (static_cast<unsigned char>(at(k)) >= 0x80) return "non-ASCII element name" + where(i);
      int attributes = 0;
      for (;;) {
        k = skip_ws(k);
        if (at(k) == '/') {
          if (at(k + 1) != '>') return "'/' not followed by '>' in a tag" + where(k);
          i = k + 2;
          break;
        }
        if (at(k) == '>') {
          open.push_back(name);
          if (static_cast<int>(open.size()) > kMaxXmlDepth) {
            return "elements nested deeper than " + std::to_string(kMaxXmlDepth) + where(i);
          }
          i = k + 1;
          break;
        }
        if (++attributes > kMaxXmlAttributes) {
          return "more than " + std::to_string(kMaxXmlAttributes) + " attributes on element '" +
                 std::string(name.substr(0, 64)) + "'" + where(i);
        }
        k = read_attribute(k);
        if (k == std::string_view::npos) {
          return "malformed attribute (attribute values must be quoted) in element '" +
                 std::string(name.substr(0, 64)) + "'" + where(i);
        }
      }
    } else {
      return "'<' that does not start a tag" + where(i);
    }
  }
  if (!open.empty()) return "element '" + std::string(open.back().substr(0, 64)) + "' is not closed";
  return "";
}

// ---------------------------------------------------------------------------
// 2b. Character references, decoded alike for both parsers.
//
// TinyXML decodes "&#N;" by the document's declared encoding: as UTF-8 only
// when the declaration says encoding="UTF-8", otherwise ("legacy") as the
// low byte of N (&#xFF; becomes the lone byte 0xFF, &#x141; becomes 'A'); and
// it encodes surrogates (&#xD800;) as if they were characters. The text is
// UTF-8 whatever the declaration says, so every reference to a non-ASCII
// character is replaced here by that character's UTF-8 bytes, which both
// parses then copy as they are; ASCII references are left to TinyXML, which
// reads them alike in both modes. A reference to no Unicode scalar value, or
// to U+0000, is refused naming the element. Comments and CDATA are copied.

/// "" with the decoded text in `out`, or why not (naming the element).
std::string decode_references(std::string_view s, std::string& out) {
  out.clear();
  out.reserve(s.size());
  std::string_view element = "robot";  // the element whose tag opened last
  for (std::size_t i = 0; i < s.size();) {
    const std::string_view rest = s.substr(i);
    if (rest.starts_with("<!--") || rest.starts_with("<![CDATA[")) {
      const std::size_t e = s.find(rest[1] == '!' && rest[2] == '-' ? "-->" : "]]>", i);
      const std::size_t stop = e == std::string_view::npos ? s.size() : e + 3;  // the pre-scan checked the end
      out.append(s.substr(i, stop - i));
      i = stop;
      continue;
    }
    if (s[i] == '<' && i + 1 < s.size() && is_name_start(s[i + 1])) {
      std::size_t k = i + 1;
      while (k < s.size() && is_name_char(s[k])) ++k;
      element = s.substr(i + 1, std::min<std::size_t>(k - i - 1, 64));
    }
    if (!rest.starts_with("&#")) {
      out += s[i++];
      continue;
    }
    const bool hex = rest.size() > 2 && (rest[2] == 'x');
    std::size_t k = hex ? 3 : 2;
    std::uint32_t cp = 0;
    std::size_t digits = 0;
    for (; k < rest.size() && digits <= 8; ++k, ++digits) {
      const char c = rest[k];
      int d = -1;
      if (c >= '0' && c <= '9') d = c - '0';
      else if (hex && c >= 'a' && c <= 'f') d = c - 'a' + 10;
      else if (hex && c >= 'A' && c <= 'F') d = c - 'A' + 10;
      if (d < 0) break;
      cp = cp * (hex ? 16u : 10u) + static_cast<std::uint32_t>(d);
    }
    const std::string where = "element <" + std::string(element) + "> (byte " + std::to_string(i) + ")";
    if (digits == 0 || digits > 8 || k >= rest.size() || rest[k] != ';') {
      return where + ": malformed character reference '" + text::escape_control(text::utf8_prefix(rest, std::min(k + 1, std::size_t{16}))) +
             "' (write &#NNN; or &#xHHH;)";
    }
    const std::string ref(rest.substr(0, k + 1));
    if (!text::is_scalar_value(cp) || cp == 0) {
      return where + ": character reference '" + ref + "' is not a Unicode scalar value" +
             (cp == 0 ? " allowed in XML (U+0000)" : " (surrogates U+D800-U+DFFF and values above U+10FFFF are not characters)");
    }
    if (cp < 0x80) {
      out.append(ref);  // TinyXML decodes ASCII alike in both modes ('&#60;' must stay a reference)
    } else {
      text::append_utf8(out, cp);
    }
    i += k + 1;
  }
  return "";
}

/// "" if a name of the model is printable text a reader sees as it is, else why not. ("..", "/" are data:
/// names are never paths.)
std::string name_problem(const std::string& name) {
  if (name.size() > kMaxUrdfNameBytes)
    return "the name has " + std::to_string(name.size()) + " bytes: at most " + std::to_string(kMaxUrdfNameBytes) +
           " are accepted";
  const auto code_at = [&](std::size_t at) {
    std::uint32_t cp = 0;
    text::utf8_length(name, at, cp);
    char code[16];
    std::snprintf(code, sizeof code, "U+%04X", static_cast<unsigned>(cp));
    return std::string(code) + " at byte " + std::to_string(at);
  };
  if (name.empty()) return "the name is empty (every robot, link and joint needs one)";
  if (text::is_blank(name)) return "the name is only white space (every robot, link and joint needs a visible one)";
  if (const std::size_t at = text::control_at(name); at != std::string::npos)
    return "the name holds the control character " + code_at(at) + " (C0, DEL and C1 controls are refused in names)";
  if (const std::size_t at = text::bidi_control_at(name); at != std::string::npos)
    return "the name holds the bidirectional formatting control " + code_at(at) +
           " (U+061C, U+200E, U+200F, U+202A..U+202E, U+2066..U+2069 reorder what a reader sees; refused in names)";
  return "";
}

// ---------------------------------------------------------------------------
// 4. urdfdom with console_bridge captured.

/// console_bridge's output handler is process-global: one parse at a time.
std::mutex g_console_mutex;

class CaptureHandler final : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    // Errors only: urdfdom's warnings are about visual materials (not used
    // here), its debug and info lines are chatter.
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && messages.size() < kMaxErrors) messages.push_back(text);
  }
  std::vector<std::string> messages;
};

class HandlerScope {
 public:
  explicit HandlerScope(CaptureHandler* h) : lock_(g_console_mutex) { console_bridge::useOutputHandler(h); }
  ~HandlerScope() { console_bridge::restorePreviousOutputHandler(); }
  HandlerScope(const HandlerScope&) = delete;
  HandlerScope& operator=(const HandlerScope&) = delete;

 private:
  std::lock_guard<std::mutex> lock_;
};

/// urdfdom's messages for a broken tree, made explicit.
std::string explain(const std::string& msg) {
  if (msg.find("Two root links found") != std::string::npos) {
    return msg + " (several links are no joint's child: a URDF robot is one tree with one root link, the free base)";
  }
  if (msg.find("No root link found") != std::string::npos) {
    return msg + " (every link is some joint's child: the joints form a closed loop)";
  }
  return msg;
}

// ---------------------------------------------------------------------------
// 5. Geometry and inertia.

Placement compose(const Placement& a, const Placement& b) {
  Placement c;
  c.R = a.R * b.R;
  c.p = a.R * b.p + a.p;
  return c;
}

Placement placement_of(const urdf::Pose& pose) {
  Placement x;
  const urdf::Rotation& r = pose.rotation;
  x.R = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
  x.p = Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return x;
}

bool finite(const Placement& x) { return x.R.allFinite() && x.p.allFinite(); }

/// "" if I (symmetric, kg m^2) is positive definite and its principal moments
/// obey the triangle inequality, else the rule broken.
std::string inertia_problem(const Matrix3d& I) {
  if (!I.allFinite()) return "inertia has non-finite entries";
  const Eigen::SelfAdjointEigenSolver<Matrix3d> es(I, Eigen::EigenvaluesOnly);
  const Vector3d l = es.eigenvalues();  // ascending
  if (!(l(0) > kPdTol * std::abs(l(2))) || !(l(2) > 0.0)) {
    return "inertia not positive definite (principal moments " + std::to_string(l(0)) + ", " +
           std::to_string(l(1)) + ", " + std::to_string(l(2)) + " kg m^2)";
  }
  if (!(l(0) + l(1) >= l(2) * (1.0 - kTriangleTol))) {
    return "principal moments break the triangle inequality (" + std::to_string(l(0)) + " + " +
           std::to_string(l(1)) + " < " + std::to_string(l(2)) + " kg m^2)";
  }
  return "";
}

/// "" if I (symmetric, kg m^2) is positive semi-definite and its principal
/// moments obey the triangle inequality (a link merged into a body: a point
/// mass or a thin rod qualifies), else the rule broken.
std::string merged_link_inertia_problem(const Matrix3d& I) {
  if (!I.allFinite()) return "inertia has non-finite entries";
  const Eigen::SelfAdjointEigenSolver<Matrix3d> es(I, Eigen::EigenvaluesOnly);
  const Vector3d l = es.eigenvalues();  // ascending
  if (!(l(0) >= -kPdTol * std::abs(l(2)))) {
    return "inertia not positive semi-definite (principal moments " + std::to_string(l(0)) + ", " +
           std::to_string(l(1)) + ", " + std::to_string(l(2)) + " kg m^2)";
  }
  if (!(l(0) + l(1) >= l(2) * (1.0 - kTriangleTol) - kPdTol * std::abs(l(2)))) {
    return "principal moments break the triangle inequality (" + std::to_string(l(0)) + " + " +
           std::to_string(l(1)) + " < " + std::to_string(l(2)) + " kg m^2)";
  }
  return "";
}

/// A link's inertia expressed in its body's frame (one term of a merge).
struct InertiaTerm {
  double mass = 0.0;
  Vector3d com = Vector3d::Zero();
  Matrix3d I_com = Matrix3d::Zero();
};

/// Exact composite of rigidly joined parts: mass sum, mass-weighted centre of
/// mass, each part's inertia moved to the common centre by the parallel-axis
/// theorem I + m (|d|^2 E - d d^T), d = c_part - c.
BodyInertia combine(const std::vector<InertiaTerm>& terms) {
  BodyInertia b;
  Vector3d first = Vector3d::Zero();
  for (const InertiaTerm& t : terms) {
    b.mass += t.mass;
    first += t.mass * t.com;
  }
  if (!(b.mass > 0.0)) return b;
  b.com = first / b.mass;
  for (const InertiaTerm& t : terms) {
    const Vector3d d = t.com - b.com;
    b.I_com += t.I_com + t.mass * (d.squaredNorm() * Matrix3d::Identity() - d * d.transpose());
  }
  b.I_com = (0.5 * (b.I_com + b.I_com.transpose())).eval();  // eval: no aliasing with the transpose
  return b;
}

/// urdfdom 3.0.1 reports a bad value through console_bridge with the value inside the printf format
/// (CONSOLE_BRIDGE_logError(e.what())): a '%' in an attribute or a text is read as a conversion, and
/// "%n" writes to memory. So no element name, attribute or text may hold one (comments may: urdfdom
/// never reads them); the walk is on TinyXML's view, after character references (&#37;) are decoded.
/// Returns the first offender's description, or "".
std::string percent_problem(const std::string& text) {
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  if (doc.Error()) return "";  // urdfdom refuses it with TinyXML's own message
  std::vector<const TiXmlNode*> stack = {&doc};
  const std::string rule =
      ": '%' is not accepted in URDF names, values or text (urdfdom passes them to printf as its format)";
  while (!stack.empty()) {
    const TiXmlNode* node = stack.back();
    stack.pop_back();
    if (const TiXmlElement* e = node->ToElement()) {
      const std::string tag = text::escape_control(text::utf8_prefix(e->Value(), 80));
      if (std::string_view(e->Value()).find('%') != std::string_view::npos) return "element <" + tag + ">" + rule;
      for (const TiXmlAttribute* a = e->FirstAttribute(); a != nullptr; a = a->Next())
        if (std::string_view(a->Value()).find('%') != std::string_view::npos ||
            std::string_view(a->Name()).find('%') != std::string_view::npos)
          return "element <" + tag + "> attribute '" + text::escape_control(text::utf8_prefix(a->Name(), 80)) + "'" +
                 rule;
    } else if (node->ToText() != nullptr && std::string_view(node->Value()).find('%') != std::string_view::npos) {
      const TiXmlNode* parent = node->Parent();
      return "the text of element <" + text::escape_control(text::utf8_prefix(parent != nullptr ? parent->Value() : "?", 80)) +
             ">" + rule;
    }
    for (const TiXmlNode* c = node->LastChild(); c != nullptr; c = c->PreviousSibling())
      if (c->ToElement() != nullptr || c->ToText() != nullptr) stack.push_back(c);
  }
  return "";
}

/// urdfdom refuses a revolute or prismatic joint without <limit> at parse
/// time; MuJoCo and the field read it as unlimited. Such joints get
/// <limit effort="0" velocity="0"/> (urdfdom's placeholders, read back as "no
/// limit"), and their names go to `patched`. The text is printed again only
/// when a limit was added (so every other document reaches urdfdom as it was).
void add_missing_limits(std::string& text, std::vector<std::string>& patched) {
  patched.clear();
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  if (doc.Error()) return;  // urdfdom refuses it with TinyXML's own message
  TiXmlElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) return;
  for (TiXmlElement* j = robot->FirstChildElement("joint"); j != nullptr; j = j->NextSiblingElement("joint")) {
    const char* type = j->Attribute("type");
    if (type == nullptr || (std::string_view(type) != "revolute" && std::string_view(type) != "prismatic")) continue;
    if (j->FirstChildElement("limit") != nullptr) continue;
    TiXmlElement limit("limit");
    limit.SetAttribute("effort", "0");
    limit.SetAttribute("velocity", "0");
    j->InsertEndChild(limit);
    const char* name = j->Attribute("name");
    patched.emplace_back(name != nullptr ? name : "");
  }
  if (patched.empty()) return;
  TiXmlPrinter printer;
  doc.Accept(&printer);
  text = printer.CStr();
}

/// Elements of the document the dynamics never read (Gazebo extensions,
/// transmissions, safety controllers, calibration, ...), each name once, in
/// the order first met. <visual>, <collision> and <material> are geometry
/// the loader knowingly skips and are not listed.
std::vector<std::string> ignored_elements(const std::string& text) {
  std::vector<std::string> names;
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  if (doc.Error()) return names;
  const TiXmlElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) return names;
  auto note = [&](const char* tag) {
    const std::string t = text::escape_control(text::utf8_prefix(tag, 64));
    if (std::find(names.begin(), names.end(), t) == names.end()) names.push_back(t);
  };
  static constexpr std::string_view kRobotKids[] = {"link", "joint", "material"};
  static constexpr std::string_view kLinkKids[] = {"inertial", "visual", "collision"};
  static constexpr std::string_view kJointKids[] = {"origin", "parent", "child", "axis", "limit", "dynamics", "mimic"};
  auto known = [](std::string_view tag, const auto& list) {
    return std::find(std::begin(list), std::end(list), tag) != std::end(list);
  };
  for (const TiXmlElement* e = robot->FirstChildElement(); e != nullptr; e = e->NextSiblingElement()) {
    const std::string_view tag = e->Value();
    if (!known(tag, kRobotKids)) {
      note(e->Value());
      continue;
    }
    if (tag == "material") continue;
    for (const TiXmlElement* c = e->FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
      const std::string_view ctag = c->Value();
      if (tag == "link" ? !known(ctag, kLinkKids) : !known(ctag, kJointKids)) note(c->Value());
    }
  }
  return names;
}

/// The robot's <joint> children as the document has them (TinyXML, as urdfdom reads them).
struct DocJoint {
  std::string name, parent, child;
};
std::vector<DocJoint> document_joints(const std::string& text) {
  std::vector<DocJoint> joints;
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  if (doc.Error()) return joints;
  const TiXmlElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) return joints;
  auto link_of = [](const TiXmlElement* j, const char* tag) {
    const TiXmlElement* e = j->FirstChildElement(tag);
    const char* l = e != nullptr ? e->Attribute("link") : nullptr;
    return std::string(l != nullptr ? l : "");
  };
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j != nullptr; j = j->NextSiblingElement("joint")) {
    const char* name = j->Attribute("name");
    joints.push_back({name != nullptr ? name : "", link_of(j, "parent"), link_of(j, "child")});
  }
  return joints;
}

/// A tree has at most one parent joint per link and no cycle. Checked before
/// urdfdom builds its tree: on a cycle urdfdom's links own each other through
/// shared_ptr child lists and are never freed.
void check_tree_shape(const std::vector<DocJoint>& joints, Errors& err) {
  std::map<std::string, std::vector<std::string>> parents_of;  // child link -> joints naming it
  std::map<std::string, std::string> parent_link;               // child link -> parent link
  for (const DocJoint& j : joints) {
    if (j.child.empty()) continue;  // urdfdom reports it
    parents_of[j.child].push_back(j.name);
    parent_link[j.child] = j.parent;
  }
  for (const auto& [child, names] : parents_of) {
    if (names.size() > 1) {
      std::string list;
      for (const std::string& n : names) list += (list.empty() ? "'" : ", '") + n + "'";
      err.add(link_el(child), "child of several joints (" + list + "): a closed loop, a URDF robot is a tree");
    }
  }
  if (err.any()) return;
  // One parent each: walk up from every link; a walk that meets itself is a cycle.
  std::map<std::string, int> state;  // 0 unseen, 1 on the current walk, 2 done
  for (const auto& [start, unused] : parent_link) {
    std::vector<std::string> walk;
    std::string l = start;
    for (;;) {
      int& st = state[l];
      if (st == 1) {  // back on this walk: l is on a cycle
        err.add(link_el(l), "on a closed loop of joints (every link of it is another's child): a URDF robot is a tree");
        break;
      }
      if (st == 2) break;
      st = 1;
      walk.push_back(l);
      const auto it = parent_link.find(l);
      if (it == parent_link.end()) break;  // a root
      l = it->second;
    }
    for (const std::string& w : walk) state[w] = 2;
  }
}

bool is_moving_type(int type) {
  return type == urdf::Joint::REVOLUTE || type == urdf::Joint::CONTINUOUS || type == urdf::Joint::PRISMATIC;
}
/// A moving joint of the model: a mimic joint is locked at its offset (a fixed joint there).
bool is_moving(const urdf::Joint& j) { return is_moving_type(j.type) && !j.mimic; }

/// The joint's own motion at position q (rad or m) about/along the unit axis a.
Placement joint_motion(const urdf::Joint& j, double q) {
  Placement x;
  Vector3d a(j.axis.x, j.axis.y, j.axis.z);
  if (!(a.norm() >= kMinAxisNorm) || !a.allFinite()) return x;
  a.normalize();
  if (j.type == urdf::Joint::PRISMATIC) {
    x.p = q * a;
  } else {
    x.R = Eigen::AngleAxisd(q, a).toRotationMatrix();
  }
  return x;
}

/// Checks one joint on its own (type, mimic, dynamics, axis, limits).
void check_joint(const urdf::Joint& j, Errors& err) {
  const std::string el = joint_el(j.name);
  switch (j.type) {
    case urdf::Joint::FLOATING:
      err.add(el, "type 'floating' is not supported (the root link is the only free body)");
      break;
    case urdf::Joint::PLANAR:
      err.add(el, "type 'planar' is not supported (revolute, continuous, prismatic or fixed)");
      break;
    case urdf::Joint::UNKNOWN:
      err.add(el, "unknown joint type");
      break;
    default:
      break;
  }
  if (j.dynamics) {
    const double d = j.dynamics->damping, f = j.dynamics->friction;
    if (!std::isfinite(d) || !std::isfinite(f)) err.add(el, "<dynamics> has non-finite numbers");
    if (d < 0.0) err.add(el, "<dynamics> damping < 0 (a loss takes energy out)");
    if (f < 0.0) err.add(el, "<dynamics> friction < 0 (a loss takes energy out)");
  }
  if (j.mimic && !std::isfinite(j.mimic->offset)) err.add(el, "<mimic> offset is not finite");
  if (!finite(placement_of(j.parent_to_joint_origin_transform))) err.add(el, "origin has non-finite numbers");
  if (!is_moving_type(j.type)) return;
  const Vector3d a(j.axis.x, j.axis.y, j.axis.z);
  if (!a.allFinite()) {
    err.add(el, "axis has non-finite numbers");
  } else if (!(a.norm() >= kMinAxisNorm)) {
    err.add(el, "axis is zero (a moving joint needs a direction)");
  }
  if (j.limits) {
    const urdf::JointLimits& l = *j.limits;
    if (!std::isfinite(l.lower) || !std::isfinite(l.upper) || !std::isfinite(l.velocity) || !std::isfinite(l.effort)) {
      err.add(el, "limit has non-finite numbers");
    }
    if (j.type != urdf::Joint::CONTINUOUS && l.lower > l.upper) err.add(el, "limit lower > upper");
    if (l.velocity < 0.0) err.add(el, "limit velocity < 0");
    if (l.effort < 0.0) err.add(el, "limit effort < 0");
  }
}

/// Checks one link's own <inertial>; returns its term in the link's frame.
bool link_term(const urdf::Link& link, InertiaTerm& t, Errors& err) {
  t = InertiaTerm{};
  if (!link.inertial) return true;
  const urdf::Inertial& in = *link.inertial;
  const std::string el = link_el(link.name);
  const Placement o = placement_of(in.origin);
  Matrix3d I;
  I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  if (!std::isfinite(in.mass) || !I.allFinite() || !finite(o)) {
    err.add(el, "inertial has non-finite numbers");
    return false;
  }
  if (in.mass < 0.0) {
    err.add(el, "mass < 0");
    return false;
  }
  // A link merged into a body may be a point mass, a rod or massless: only
  // the merged body is held to positive definiteness (after the walk).
  const std::string problem = merged_link_inertia_problem(I);
  if (!problem.empty()) {
    err.add(el, problem);
    return false;
  }
  t.mass = in.mass;
  t.com = o.p;
  t.I_com = o.R * I * o.R.transpose();
  return true;
}

}  // namespace

bool load_urdf(const std::string& urdf_text, spatial::SpatialModel& out, std::vector<UrdfError>& errors,
               std::vector<UrdfWarning>* warnings, const LoadOptions& options) {
  errors.clear();
  std::vector<UrdfWarning> local_warnings;
  std::vector<UrdfWarning>& warn = warnings != nullptr ? *warnings : local_warnings;
  warn.clear();
  out = spatial::SpatialModel{};
  Errors err(errors);
  try {
    // 1. Size and NUL.
    if (urdf_text.size() > kMaxUrdfBytes) {
      err.add("robot", "URDF text of " + std::to_string(urdf_text.size()) + " bytes, more than the " +
                           std::to_string(kMaxUrdfBytes) + " accepted");
      return false;
    }
    if (urdf_text.find('\0') != std::string::npos) {
      err.add("robot", "URDF text contains a NUL byte");
      return false;
    }
    if (const std::size_t at = text::invalid_utf8_at(urdf_text); at != std::string::npos) {
      err.add("robot", "URDF text is not UTF-8 (byte " + std::to_string(at) + " starts no UTF-8 sequence)");
      return false;
    }
    // 2. Nesting depth (stack safety of TinyXML).
    if (const std::string why = prescan_xml(urdf_text); !why.empty()) {
      err.add("robot", "XML not accepted: " + why);
      return false;
    }
    // 2b. Character references as UTF-8, the same for both parses below.
    std::string decoded;
    if (const std::string why = decode_references(urdf_text, decoded); !why.empty()) {
      err.add("robot", "XML not accepted: " + why);
      return false;
    }
    // 2c. No '%' where urdfdom could print it.
    if (const std::string why = percent_problem(decoded); !why.empty()) {
      err.add("robot", "XML not accepted: " + why);
      return false;
    }
    // 3 + 4. Parse.
    const std::vector<DocJoint> doc_joints = document_joints(decoded);
    std::map<std::string, int> doc_order;
    for (std::size_t k = 0; k < doc_joints.size(); ++k) doc_order.emplace(doc_joints[k].name, static_cast<int>(k));
    // urdfdom builds its tree recursively, one level per link of the longest
    // chain: the joint count (fixed ones included) bounds that depth, so
    // its stack use, on any thread.
    if (doc_joints.size() > kMaxUrdfJoints) {
      err.add("robot", std::to_string(doc_joints.size()) + " joints (fixed ones included), more than the " +
                           std::to_string(kMaxUrdfJoints) + " accepted");
      return false;
    }
    check_tree_shape(doc_joints, err);
    if (err.any()) return false;
    // 2d. What urdfdom would refuse but the field writes: revolute and
    // prismatic joints without <limit> (read as unlimited).
    std::vector<std::string> unlimited;
    std::string parsed = decoded;
    add_missing_limits(parsed, unlimited);
    urdf::ModelInterfaceSharedPtr model;
    CaptureHandler handler;
    {
      HandlerScope scope(&handler);
      try {
        model = urdf::parseURDF(parsed);
      } catch (const std::exception& e) {
        handler.messages.push_back(std::string("urdfdom threw: ") + e.what());
      }
    }
    for (const std::string& m : handler.messages) err.add("robot", explain(m));
    if (!model && !err.any()) err.add("robot", "urdfdom could not parse the document");
    if (err.any()) return false;
    out.name = model->getName();
    // Names travel into protobuf strings, figures, pages and topics: printable text only.
    if (const std::string why = name_problem(out.name); !why.empty())
      err.add("robot '" + text::escape_control(text::utf8_prefix(out.name, 80)) + "'", why);
    for (const auto& [name, link] : model->links_)
      if (const std::string why = name_problem(name); !why.empty())
        err.add(link_el(text::escape_control(text::utf8_prefix(name, 80))), why);
    for (const auto& [name, joint] : model->joints_)
      if (const std::string why = name_problem(name); !why.empty())
        err.add(joint_el(text::escape_control(text::utf8_prefix(name, 80))), why);
    if (err.any()) return false;

    // 5. Joints on their own (then on: the walk needs none of them valid, so
    // the links' errors are collected too).
    for (const auto& [name, joint] : model->joints_) check_joint(*joint, err);
    const auto no_limit = [&](const std::string& name) {
      return std::find(unlimited.begin(), unlimited.end(), name) != unlimited.end();
    };

    // Pre-order depth-first walk from the root, children in document order.
    const urdf::LinkConstSharedPtr root = model->getRoot();
    auto doc_index = [&](const urdf::JointSharedPtr& j) {
      const auto it = doc_order.find(j->name);
      return it == doc_order.end() ? -1 : it->second;
    };
    struct Visit {
      const urdf::Link* link;
      const urdf::Joint* joint;  // the link's parent joint (nullptr for the root)
      int body;                  // the parent joint's body (its own if fixed)
      Placement X;               // the joint frame (the link's frame at q = 0) in that body's frame
    };
    std::vector<std::vector<InertiaTerm>> terms(1);
    std::vector<char> bad_inertial(1, 0);  // a link of the body has an <inertial> already reported
    std::map<const urdf::Link*, bool> seen;
    const BaseMount* mount = options.mount;
    std::vector<Visit> stack{{root.get(), nullptr, 0, mount != nullptr ? mount->X_base_root : Placement{}}};
    out.parent.push_back(-1);
    out.body_names.push_back(mount != nullptr ? mount->name : root->name);
    if (mount != nullptr) {
      out.frames.push_back({mount->name, 0, Placement{}});
      InertiaTerm t;
      t.mass = mount->mass;
      t.com = mount->com;
      t.I_com = mount->I_com;
      terms[0].push_back(t);
    }
    out.joint_names.emplace_back();
    out.joint_type.push_back(spatial::JointType::kRevolute);
    out.X_tree.emplace_back();
    out.axis.push_back(Vector3d::Zero());
    out.limits.emplace_back();
    out.damping.push_back(0.0);
    out.friction.push_back(0.0);
    while (!stack.empty()) {
      Visit v = stack.back();
      stack.pop_back();
      if (seen[v.link]) continue;  // a guard: the parent check above excludes revisits
      seen[v.link] = true;
      if (v.joint != nullptr && is_moving_type(v.joint->type) && v.joint->mimic) {
        // Locked at its offset: the coupling q = multiplier q_ref + offset is
        // not modelled; at q_ref = 0 the two agree.
        const urdf::Joint& j = *v.joint;
        v.X = compose(v.X, joint_motion(j, j.mimic->offset));
        warn.push_back({joint_el(j.name), "<mimic> of joint '" + j.mimic->joint_name + "': locked at its offset " +
                                               num(j.mimic->offset) + " (a fixed joint there; the coupling is not modelled)"});
      }
      if (v.joint != nullptr && is_moving(*v.joint)) {
        const urdf::Joint& j = *v.joint;
        const int i = ++out.n;
        out.parent.push_back(v.body);
        out.body_names.push_back(v.link->name);
        out.joint_names.push_back(j.name);
        out.joint_type.push_back(j.type == urdf::Joint::PRISMATIC ? spatial::JointType::kPrismatic
                                                                  : spatial::JointType::kRevolute);
        out.X_tree.push_back(v.X);
        const Vector3d a(j.axis.x, j.axis.y, j.axis.z);
        out.axis.push_back(a.norm() >= kMinAxisNorm ? Vector3d(a / a.norm()) : Vector3d::Zero());
        spatial::SpatialJointLimits lim;
        const std::string el = joint_el(j.name);
        if (no_limit(j.name)) {
          warn.push_back({el, "no <limit>: loaded as unlimited (position, velocity and effort)"});
        } else if (j.limits) {
          // urdfdom writes 0 for an absent lower, upper, velocity or effort:
          // 0 is read as "no limit" (a joint locked by its limits is written as fixed).
          if (j.type != urdf::Joint::CONTINUOUS) {
            if (j.limits->lower == 0.0 && j.limits->upper == 0.0) {
              warn.push_back({el, "<limit> lower = upper = 0 (urdfdom's value when absent): position unlimited"});
            } else {
              lim.lower = j.limits->lower;
              lim.upper = j.limits->upper;
            }
          }
          if (j.limits->velocity == 0.0) {
            warn.push_back({el, "<limit> velocity = 0 (urdfdom's value when absent): velocity unlimited"});
          } else {
            lim.velocity = j.limits->velocity;
          }
          if (j.limits->effort == 0.0) {
            warn.push_back({el, "<limit> effort = 0 (urdfdom's value when absent): effort unlimited"});
          } else {
            lim.effort = j.limits->effort;
          }
        }
        out.limits.push_back(lim);
        out.damping.push_back(j.dynamics ? j.dynamics->damping : 0.0);
        out.friction.push_back(j.dynamics ? j.dynamics->friction : 0.0);
        terms.emplace_back();
        bad_inertial.push_back(0);
        v.body = i;
        v.X = Placement{};
      }
      out.frames.push_back({v.link->name, v.body, v.X});
      InertiaTerm t;
      const bool term_ok = link_term(*v.link, t, err);
      if (!term_ok) bad_inertial[static_cast<std::size_t>(v.body)] = 1;
      if (term_ok && (t.mass > 0.0 || !t.I_com.isZero(0.0))) {
        t.com = v.X.R * t.com + v.X.p;
        t.I_com = v.X.R * t.I_com * v.X.R.transpose();
        terms[v.body].push_back(t);
      }
      std::vector<urdf::JointSharedPtr> children = v.link->child_joints;
      std::stable_sort(children.begin(), children.end(), [&](const urdf::JointSharedPtr& a, const urdf::JointSharedPtr& b) {
        return doc_index(a) < doc_index(b);
      });
      // Pushed in reverse: the first child and its whole subtree are visited
      // before the second child (recursive pre-order).
      for (auto it = children.rbegin(); it != children.rend(); ++it) {
        const urdf::Joint& j = **it;
        urdf::LinkSharedPtr child;
        model->getLink(j.child_link_name, child);
        if (!child) continue;  // urdfdom's initTree guarantees it
        const Placement X_joint = compose(v.X, placement_of(j.parent_to_joint_origin_transform));
        if (!finite(X_joint)) err.add(joint_el(j.name), "origin, composed with the fixed joints above it, is not finite");
        stack.push_back({child.get(), &j, v.body, X_joint});
      }
    }
    for (const auto& [name, link] : model->links_) {
      if (!seen[link.get()]) {
        err.add(link_el(name), "not connected to the root link '" + root->name + "' (a closed loop of joints?)");
      }
    }
    if (out.n > spatial::kMaxJoints) {
      err.add("robot", std::to_string(out.n) + " moving joints, more than the " + std::to_string(spatial::kMaxJoints) +
                           " supported");
    }
    // Bodies: the merged inertia of each, checked after merging.
    out.inertia.resize(static_cast<std::size_t>(out.n) + 1);
    for (int i = 0; i <= out.n; ++i) {
      const std::string el = link_el(out.body_names[i]);
      const std::string what = i == 0 ? "the free base (root link)" : "a moving body";
      // A body whose <inertial> was already reported is not judged again on
      // what is left of it (one error per fault).
      if (bad_inertial[static_cast<std::size_t>(i)]) continue;
      const BodyInertia b = combine(terms[i]);
      if (!(b.mass > 0.0)) {
        if (i == 0 && mount == nullptr) {
          err.add(el, what + " needs mass > 0 (no <inertial> with mass > 0 on it nor on the links fixed to it): "
                             "an arm with a fixed, massless root is mounted on a base with the scenario's robot.mount "
                             "(the base's mass, centre of mass, inertia and the root link's pose on it)");
        } else {
          err.add(el, what + " needs mass > 0 (no <inertial> with mass > 0 on it nor on the links fixed to it)");
        }
        continue;
      }
      if (!std::isfinite(b.mass) || !b.com.allFinite() || !b.I_com.allFinite()) {
        err.add(el, what + ": merged inertia is not finite");
        continue;
      }
      if (const std::string problem = inertia_problem(b.I_com); !problem.empty()) {
        err.add(el, what + " after merging its fixed links: " + problem);
        continue;
      }
      out.inertia[i] = b;
    }
    // Dropping all-zero loss vectors keeps a lossless model exactly as before.
    if (!out.has_losses()) {
      out.damping.clear();
      out.friction.clear();
    } else {
      for (int i = 1; i <= out.n; ++i)
        if (out.damping[i] != 0.0 || out.friction[i] != 0.0)
          warn.push_back({joint_el(out.joint_names[i]), "<dynamics> damping " + num(out.damping[i]) + ", friction " +
                                                            num(out.friction[i]) +
                                                            ": joint losses in the plant and the controller's model"});
    }
    if (const std::vector<std::string> ignored = ignored_elements(decoded); !ignored.empty()) {
      std::string list;
      for (const std::string& t : ignored) list += (list.empty() ? "<" : ", <") + t + ">";
      warn.push_back({"robot", "ignored (no effect on the dynamics): " + list});
    }
    if (err.any()) warn.clear();
    return !err.any();
  } catch (const std::exception& e) {
    err.add("robot", std::string("internal error while loading: ") + e.what());
    return false;
  }
}

}  // namespace capture::urdf_io
