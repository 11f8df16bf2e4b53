#include "config_keys.hpp"

#include <algorithm>
#include <set>

#include "config.hpp"

namespace r2d {

namespace {

// Where a line's comment starts: the first '#' outside double quotes and
// brackets (npos: none).
size_t comment_start(const std::string& line) {
  bool quoted = false;
  int depth = 0;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"' && (i == 0 || line[i - 1] != '\\')) quoted = !quoted;
    if (quoted) continue;
    if (c == '[' || c == '{') ++depth;
    if ((c == ']' || c == '}') && depth > 0) --depth;
    if (c == '#' && depth == 0) return i;
  }
  return std::string::npos;
}

std::string trimmed(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

bool under(const std::string& path, const std::string& parent) {
  return path.size() > parent.size() && path.compare(0, parent.size(), parent) == 0 &&
         path[parent.size()] == '.';
}

}  // namespace

const std::vector<std::string>& optional_config_keys() {
  // load_config's r.has() branches: a key added after a release, with the
  // value configurations written before it behave as.
  static const std::vector<std::string> keys = {
      "rover.wheel_contact",
      "rover.com_xyz",
      "map.max_fusion_rate",
      "map.registration",
      "channels.color",
      "traversability.appearance_reuse_tolerance",
      "traversability.bound_confidence",
      "traversability.bound_kind",
      "limits.max_tilt",
      "limits.max_bogie",
      "limits.max_rocker",
      "limits.min_clearance",
      "limits.min_tip_margin",
      "experience.appearance",
      "experience.appearance_prototypes",
      "experience.appearance_max_count",
      "onboard.reanchor_after",
      "onboard.image_lcm_url",
  };
  return keys;
}

std::vector<ConfigKey> config_keys_of_text(const std::string& yaml, const std::string& name) {
  std::vector<ConfigKey> keys;
  std::vector<std::pair<size_t, std::string>> stack;  // (indent, path) of the enclosing keys
  const std::vector<std::string>& opt = optional_config_keys();
  size_t start = 0;
  for (int line_no = 1; start <= yaml.size(); ++line_no) {
    const size_t end = std::min(yaml.find('\n', start), yaml.size());
    const std::string line = yaml.substr(start, end - start);
    start = end + 1;
    const std::string body = trimmed(line);
    if (body.empty() || body[0] == '#' || body[0] == '%' || body == "---") continue;
    const size_t hash = comment_start(line);
    const std::string code = line.substr(0, hash);
    const size_t indent = code.find_first_not_of(' ');
    const size_t colon = code.find(':');
    if (code[indent] == '-' || colon == std::string::npos)
      throw ConfigError(name, "", "line " + std::to_string(line_no) + ": not a 'key: value' line");
    while (!stack.empty() && stack.back().first >= indent) stack.pop_back();
    ConfigKey k;
    const std::string key = trimmed(code.substr(indent, colon - indent));
    k.path = stack.empty() ? key : stack.back().second + "." + key;
    k.value = trimmed(code.substr(colon + 1));
    k.comment = hash == std::string::npos ? "" : trimmed(line.substr(hash + 1));
    k.mapping = k.value.empty();
    k.line = line_no;
    k.optional = std::find(opt.begin(), opt.end(), k.path) != opt.end();
    if (k.mapping) stack.emplace_back(indent, k.path);
    keys.push_back(std::move(k));
  }
  return keys;
}

bool ConfigKeyReport::complete() const {
  return unknown.empty() && std::none_of(missing.begin(), missing.end(),
                                         [](const ConfigKey& k) { return !k.optional; });
}

ConfigKeyReport compare_config_keys(const std::string& path, const std::string& default_text) {
  const std::vector<std::string> have = config_file_keys(path);
  const std::set<std::string> in_file(have.begin(), have.end());
  const std::vector<ConfigKey> want =
      config_keys_of_text(default_text, "the default configuration");
  std::set<std::string> known;
  ConfigKeyReport r;
  std::vector<std::string> left_out;  // optional mappings the file does not have
  for (ConfigKey k : want) {
    known.insert(k.path);
    if (in_file.count(k.path)) continue;
    // Inside an optional mapping left out, every key takes the default's value.
    k.optional = k.optional || std::any_of(left_out.begin(), left_out.end(),
                                           [&](const auto& m) { return under(k.path, m); });
    if (k.mapping && k.optional) left_out.push_back(k.path);
    // A required mapping left out is listed by its keys.
    if (k.mapping && !k.optional) continue;
    r.missing.push_back(std::move(k));
  }
  for (const std::string& p : have)
    if (!known.count(p)) r.unknown.push_back(p);
  return r;
}

std::string format_config_key_report(const ConfigKeyReport& r) {
  std::string out;
  size_t required = 0, optional = 0;
  for (const ConfigKey& k : r.missing) {
    (k.optional ? optional : required) += 1;
    out += k.optional ? "optional " : "missing  ";
    out += k.path + ":";
    if (!k.value.empty()) out += " " + k.value;
    if (!k.comment.empty()) out += "  # " + k.comment;
    if (k.optional)
      out +=
          k.mapping ? "  (left out: the keys below are used)" : "  (left out: this value is used)";
    out += "\n";
  }
  for (const std::string& u : r.unknown)
    out += "unknown  " + u + "  (this release does not read it)\n";
  out += std::to_string(required) + " required key" + (required == 1 ? "" : "s") + " missing, " +
         std::to_string(optional) + " optional left out, " + std::to_string(r.unknown.size()) +
         " unknown\n";
  return out;
}

}  // namespace r2d
