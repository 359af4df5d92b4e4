// ASF (Acclaim skeleton file) reader.
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "model/data/asf_amc.h"
#include "model/data/error.h"
#include "model/data/text_scan.h"

namespace motion {
namespace {

constexpr size_t kMaxBones = 1000;  // CMU skeletons have 30

std::vector<std::string_view> tokens_of(std::string_view line, std::string_view seps = "") {
  std::vector<std::string_view> out;
  Tokens t(line, seps);
  std::string_view tok;
  while (t.next(tok)) out.push_back(tok);
  return out;
}

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

bool valid_order(const std::string& o) {
  std::string s = o;
  std::sort(s.begin(), s.end());
  return s == "XYZ";
}

class AsfParser {
 public:
  AsfParser(const std::string& text, const std::string& name) : lines_(text, name) {}

  Asf run() {
    std::string_view line;
    std::string section;
    bool in_bone = false, seen_bonedata = false, seen_hierarchy = false, in_hierarchy = false;
    AsfBone bone;
    std::unordered_map<std::string, int> index;
    std::vector<std::vector<int>> children;
    while (lines_.next(line)) {
      const std::string_view t = trim(line);
      if (t.empty() || t[0] == '#') continue;
      const auto tok = tokens_of(t);
      if (t[0] == ':') {
        if (in_bone) lines_.fail("new section " + std::string(tok[0]) + " inside a bone's begin/end");
        if (in_hierarchy) lines_.fail("new section " + std::string(tok[0]) + " before the hierarchy's end");
        section = lower(tok[0]);
        if (section == ":name" && tok.size() > 1) asf_.name = tok[1];
        if ((section == ":bonedata" && seen_bonedata) || (section == ":hierarchy" && seen_hierarchy))
          lines_.fail("repeated section " + section);
        if (section == ":bonedata") seen_bonedata = true;
        if (section == ":hierarchy") {
          seen_hierarchy = true;
          children.assign(asf_.bones.size(), {});
        }
        continue;
      }
      if (section == ":units") {
        units(tok);
      } else if (section == ":root") {
        root(tok);
      } else if (section == ":bonedata") {
        if (tok[0] == "begin") {
          if (in_bone) lines_.fail("'begin' inside a bone (missing 'end')");
          if (asf_.bones.size() >= kMaxBones) lines_.fail("more than " + std::to_string(kMaxBones) + " bones");
          in_bone = true;
          bone = AsfBone{};
          bone_line_ = lines_.line_no();
        } else if (tok[0] == "end") {
          if (!in_bone) lines_.fail("'end' without 'begin'");
          finish_bone(bone, index);
          in_bone = false;
        } else if (!in_bone) {
          lines_.fail("bone data outside begin/end: '" + std::string(tok[0]) + "'");
        } else {
          bone_field(tok, t, bone);
        }
      } else if (section == ":hierarchy") {
        if (tok[0] == "begin") {
          in_hierarchy = true;
        } else if (tok[0] == "end") {
          if (!in_hierarchy) lines_.fail("hierarchy 'end' without 'begin'");
          in_hierarchy = false;
        } else {
          if (!in_hierarchy) lines_.fail("hierarchy line outside begin/end");
          hierarchy_line(tok, index, children);
        }
      }
      // :version, :documentation and unknown sections carry nothing we need.
    }
    if (in_bone) lines_.fail("unexpected end of file inside a bone (missing 'end')");
    if (in_hierarchy) lines_.fail("unexpected end of file inside the hierarchy (missing 'end')");
    if (!seen_bonedata) lines_.fail("missing :bonedata section");
    if (!seen_hierarchy) lines_.fail("missing :hierarchy section");
    if (children.size() < asf_.bones.size()) children.resize(asf_.bones.size());
    order(children);
    return asf_;
  }

 private:
  double number(std::string_view t, const std::string& what, bool allow_inf = false) {
    auto v = allow_inf ? parse_double_or_inf(t) : parse_double(t);
    if (!v) lines_.fail(what + ": '" + std::string(t) + "' is not a finite number");
    return *v;
  }
  double angle(std::string_view t, const std::string& what, bool allow_inf = false) {
    const double v = number(t, what, allow_inf);
    return asf_.degrees ? v : v * 180 / 3.14159265358979323846;
  }
  void need(const std::vector<std::string_view>& tok, size_t n, const std::string& what) {
    if (tok.size() != n) lines_.fail(what + " needs " + std::to_string(n - 1) + " values, got " + std::to_string(tok.size() - 1));
  }

  void units(const std::vector<std::string_view>& tok) {
    if (tok[0] == "length") {
      need(tok, 2, "length");
      asf_.length_unit = number(tok[1], "length unit");
      if (!(asf_.length_unit > 0)) lines_.fail("length unit must be positive");
    } else if (tok[0] == "angle") {
      need(tok, 2, "angle");
      const std::string a = lower(tok[1]);
      if (a != "deg" && a != "rad") lines_.fail("angle unit must be deg or rad, got '" + std::string(tok[1]) + "'");
      asf_.degrees = a == "deg";
    }
  }

  void root(const std::vector<std::string_view>& tok) {
    if (tok[0] == "order") {
      asf_.root_order.clear();
      for (size_t i = 1; i < tok.size(); ++i) {
        std::string o(tok[i]);
        for (char& c : o) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
        if (o.size() != 2 || (o[0] != 'T' && o[0] != 'R') || o[1] < 'X' || o[1] > 'Z') lines_.fail("bad root order entry '" + o + "'");
        if (std::count(asf_.root_order.begin(), asf_.root_order.end(), o)) lines_.fail("root order repeats " + o);
        asf_.root_order.push_back(o);
      }
    } else if (tok[0] == "axis") {
      need(tok, 2, "root axis");
      asf_.root_axis = std::string(tok[1]);
      for (char& c : asf_.root_axis) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      if (!valid_order(asf_.root_axis)) lines_.fail("root axis order must be a permutation of XYZ");
    } else if (tok[0] == "position" || tok[0] == "orientation") {
      need(tok, 4, std::string(tok[0]));
      auto& v = tok[0] == "position" ? asf_.root_position : asf_.root_orientation;
      for (int i = 0; i < 3; ++i) v[i] = tok[0] == "position" ? number(tok[i + 1], "root position") : angle(tok[i + 1], "root orientation");
    }
  }

  void bone_field(const std::vector<std::string_view>& tok, std::string_view line, AsfBone& b) {
    const std::string key(tok[0]);
    if (key == "id") {
      need(tok, 2, "id");
      auto v = parse_int(tok[1]);
      if (!v) lines_.fail("bad bone id '" + std::string(tok[1]) + "'");
      b.id = static_cast<int>(*v);
    } else if (key == "name") {
      need(tok, 2, "name");
      b.name = tok[1];
    } else if (key == "direction") {
      need(tok, 4, "direction");
      for (int i = 0; i < 3; ++i) b.direction[i] = number(tok[i + 1], "direction");
    } else if (key == "length") {
      need(tok, 2, "length");
      b.length = number(tok[1], "length");
      if (b.length < 0) lines_.fail("negative bone length");
    } else if (key == "axis") {
      need(tok, 5, "axis");
      for (int i = 0; i < 3; ++i) b.axis[i] = angle(tok[i + 1], "axis");
      b.axis_order = std::string(tok[4]);
      for (char& c : b.axis_order) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      if (!valid_order(b.axis_order)) lines_.fail("axis order must be a permutation of XYZ, got '" + std::string(tok[4]) + "'");
    } else if (key == "dof") {
      b.dofs.clear();
      for (size_t i = 1; i < tok.size(); ++i) {
        const std::string d = lower(tok[i]);
        if (d != "rx" && d != "ry" && d != "rz") lines_.fail("dof '" + d + "' is not supported (only rx, ry, rz)");
        if (std::count(b.dofs.begin(), b.dofs.end(), d)) lines_.fail("dof " + d + " repeated");
        b.dofs.push_back(d);
      }
    } else if (key == "limits" || line[0] == '(') {
      const auto nums = tokens_of(key == "limits" ? line.substr(6) : line, "()");
      if (nums.size() % 2) lines_.fail("limits need (min max) pairs");
      for (size_t i = 0; i < nums.size(); i += 2)
        b.limits.emplace_back(angle(nums[i], "limit", true), angle(nums[i + 1], "limit", true));
      if (b.limits.size() > 3) lines_.fail("more limits than dofs");
    } else if (key != "bodymass" && key != "cofmass") {
      lines_.fail("unknown bone field '" + key + "'");
    }
  }

  void finish_bone(AsfBone& b, std::unordered_map<std::string, int>& index) {
    if (b.name.empty()) lines_.fail_at(bone_line_, "bone without a name");
    if (b.name == "root") lines_.fail_at(bone_line_, "a bone may not be called 'root'");
    if (index.count(b.name)) lines_.fail_at(bone_line_, "duplicate bone name '" + b.name + "'");
    if (!b.limits.empty() && b.limits.size() != b.dofs.size())
      lines_.fail("bone " + b.name + " has " + std::to_string(b.dofs.size()) + " dofs but " +
                  std::to_string(b.limits.size()) + " limits");
    const double n = std::sqrt(b.direction[0] * b.direction[0] + b.direction[1] * b.direction[1] + b.direction[2] * b.direction[2]);
    if (b.length > 0 && !(n > 1e-9)) lines_.fail_at(bone_line_, "bone " + b.name + " has a zero direction");
    if (n > 1e-9)
      for (double& c : b.direction) c /= n;
    index[b.name] = static_cast<int>(asf_.bones.size());
    asf_.bones.push_back(std::move(b));
  }

  void hierarchy_line(const std::vector<std::string_view>& tok, std::unordered_map<std::string, int>& index,
                      std::vector<std::vector<int>>& children) {
    auto find = [&](std::string_view n) {
      if (n == "root") return -1;
      auto it = index.find(std::string(n));
      if (it == index.end()) lines_.fail("unknown bone '" + std::string(n) + "' in the hierarchy");
      return it->second;
    };
    const int parent = find(tok[0]);
    for (size_t i = 1; i < tok.size(); ++i) {
      const int c = find(tok[i]);
      if (c < 0) lines_.fail("root cannot be a child");
      if (assigned_.count(c)) lines_.fail("bone '" + std::string(tok[i]) + "' has two parents");
      assigned_.insert({c, parent});
      asf_.bones[c].parent = parent;
      (parent < 0 ? root_children_ : children[parent]).push_back(c);
    }
  }

  // Depth-first order from the root; a bone not reached has no path to the root.
  void order(const std::vector<std::vector<int>>& children) {
    std::vector<int> stack(root_children_.rbegin(), root_children_.rend());
    std::vector<bool> reached(asf_.bones.size());
    while (!stack.empty()) {
      const int b = stack.back();
      stack.pop_back();
      asf_.order.push_back(b);
      reached[b] = true;
      for (auto it = children[b].rbegin(); it != children[b].rend(); ++it) stack.push_back(*it);
    }
    for (size_t b = 0; b < asf_.bones.size(); ++b)
      if (!reached[b])
        lines_.fail("bone '" + asf_.bones[b].name + "' is not connected to the root in the hierarchy");
  }

  Lines lines_;
  Asf asf_;
  int bone_line_ = 0;
  std::unordered_map<int, int> assigned_;
  std::vector<int> root_children_;
};

}  // namespace

Asf parse_asf(const std::string& text, const std::string& name) {
  check_text(text, name);
  return AsfParser(text, name).run();
}

}  // namespace motion
