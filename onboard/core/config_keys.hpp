// What a configuration file lacks or holds beyond this release's keys, for
// a rover team upgrading: every key stays required (load_config stops at the
// first missing one), so an older r2d.yaml fails with one key at a time;
// this lists them all at once, each with the default's value and comment,
// and the keys this release does not read (a typo in an optional key would
// otherwise be silently ignored).
#pragma once

#include <string>
#include <vector>

namespace r2d {

// A key of the default configuration, as written there.
struct ConfigKey {
  std::string path;     // dotted, e.g. "onboard.refresh_nice"
  std::string value;    // as written ("" for a mapping such as map.registration)
  std::string comment;  // the line's trailing comment, without '#'
  int line = 0;         // 1-based, in the document it was read from
  bool mapping = false;
  // A file may leave it out (load_config then uses the default's value);
  // every key inside an optional mapping that is present is required.
  bool optional = false;
};

// This release's default configuration (config/r2d-default.yaml, built in).
const std::string& default_config_text();

// The keys of a document in the YAML subset r2d's default is written in
// (document_check.hpp), in file order. Throws ConfigError on a line it
// cannot place.
std::vector<ConfigKey> config_keys_of_text(const std::string& yaml, const std::string& name);

// The keys that load_config accepts missing (whole mappings included).
const std::vector<std::string>& optional_config_keys();

struct ConfigKeyReport {
  std::vector<ConfigKey> missing;    // in the default, not in the file
  std::vector<std::string> unknown;  // in the file, not read by this release
  // A required mapping left out is listed by its keys; an optional one by
  // itself and its keys, all optional.
  bool complete() const;  // nothing required missing and nothing unknown
};

// The file (YAML or JSON, as load_config reads it) against the default's
// keys. Throws ConfigError if the file cannot be read or parsed.
ConfigKeyReport compare_config_keys(const std::string& path,
                                    const std::string& default_text = default_config_text());

// The report as lines for a person: "missing  onboard.refresh_nice: 10  #
// nice of ...", "optional ...", "unknown  map.max_fusion_rat".
std::string format_config_key_report(const ConfigKeyReport& r);

}  // namespace r2d
