#include "document_check.hpp"

#include <cctype>
#include <cstring>

namespace r2d {

namespace {

bool key_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// Scans a double-quoted string starting at s[i] == '"'; returns the index
// past the closing quote, or npos.
size_t quoted_end(const std::string& s, size_t i) {
  for (++i; i < s.size(); ++i) {
    if (s[i] == '\\') {
      ++i;
    } else if (s[i] == '"') {
      return i + 1;
    }
  }
  return std::string::npos;
}

// The rest of a line after a value: spaces, then nothing or a comment.
bool only_comment(const std::string& s, size_t i) {
  while (i < s.size() && s[i] == ' ') ++i;
  return i == s.size() || (s[i] == '#' && i > 0 && s[i - 1] == ' ');
}

class YamlLines {
 public:
  explicit YamlLines(const std::string& text) : t_(text) {}

  std::string problem() {
    size_t at = 0;
    for (int n = 1; at <= t_.size(); ++n) {
      size_t end = t_.find('\n', at);
      if (end == std::string::npos) end = t_.size();
      std::string line = t_.substr(at, end - at);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      const std::string why = depth_ > 0 ? flow(line, 0) : check_line(line, n == 1);
      if (!why.empty()) return "line " + std::to_string(n) + ": " + why;
      at = end + 1;
    }
    if (depth_ > 0) return "a collection not closed by the end";
    if (expect_child_) return "a 'key:' without a value at the end";
    return "";
  }

 private:
  std::string check_line(const std::string& l, bool first) {
    size_t i = 0;
    while (i < l.size() && l[i] == ' ') ++i;
    if (i < l.size() && l[i] == '\t') return "a tab in the indentation";
    if (i == l.size() || l[i] == '#') return "";
    if (first && l[0] == '%') {
      return l.size() >= 9 && l.compare(0, 8, "%YAML:1.") == 0 &&
                     std::isdigit(static_cast<unsigned char>(l[8])) && only_comment(l, 9)
                 ? ""
                 : "a directive other than %YAML:1.x";
    }
    // One document: "---" at most once, before any content; no "..." end
    // marker (OpenCV loops forever on content after one; found by fuzzing).
    if (i == 0 && l.compare(0, 3, "...") == 0) return "a document end marker";
    if (i == 0 && l.compare(0, 3, "---") == 0) {
      if (n_levels_ > 0 || seen_start_) return "a second document";
      seen_start_ = true;
      return only_comment(l, 3) ? "" : "text after a document marker";
    }
    const std::string why = indentation(static_cast<int>(i));
    if (!why.empty()) return why;
    if (l[i] == '-' && (i + 1 == l.size() || l[i + 1] == ' ')) {
      i += 1;
      while (i < l.size() && l[i] == ' ') ++i;
      if (i == l.size() || l[i] == '#') return "an empty sequence item";
      // "- key: value" or "- value"; the item's further keys line up with its first.
      const size_t k = key_end(l, i);
      if (k != std::string::npos) {
        if (n_levels_ == kMaxLevels) return "nested too deep";
        levels_[n_levels_++] = static_cast<int>(i);
        return after_key(l, k);
      }
      return value(l, i);
    }
    const size_t k = key_end(l, i);
    if (k == std::string::npos) return "expected 'key: value', 'key:' or '- item'";
    return after_key(l, k);
  }

  // Block structure as r2d writes it: the first line at column 0, a line
  // indented further only under a "key:" that has no value, and a line
  // indented less only back to a column an enclosing block used. (OpenCV
  // 4.6's parser loops forever on some documents that break this.)
  std::string indentation(int col) {
    if (n_levels_ == 0) {
      if (col != 0) return "the first line is indented";
      levels_[n_levels_++] = 0;
      return "";
    }
    if (expect_child_) {
      expect_child_ = false;
      if (col <= levels_[n_levels_ - 1]) return "a 'key:' without a value and nothing under it";
      if (n_levels_ == kMaxLevels) return "nested too deep";
      levels_[n_levels_++] = col;
      return "";
    }
    while (n_levels_ > 1 && levels_[n_levels_ - 1] > col) --n_levels_;
    if (levels_[n_levels_ - 1] != col) return "indentation that matches no enclosing block";
    return "";
  }

  // If a key followed by ':' starts at i, the index of that ':'; else npos.
  static size_t key_end(const std::string& l, size_t i) {
    size_t j = i;
    if (j < l.size() && l[j] == '"') {
      j = quoted_end(l, j);
      if (j == std::string::npos) return std::string::npos;
    } else {
      while (j < l.size() && key_char(l[j])) ++j;
      if (j == i) return std::string::npos;
    }
    if (j < l.size() && l[j] == ':' && (j + 1 == l.size() || l[j + 1] == ' ')) return j;
    return std::string::npos;
  }

  std::string after_key(const std::string& l, size_t colon) {
    size_t i = colon + 1;
    while (i < l.size() && l[i] == ' ') ++i;
    if (i == l.size() || (l[i] == '#' && l[i - 1] == ' ')) {
      if (n_levels_ == kMaxLevels) return "nested too deep";
      expect_child_ = true;
      return "";
    }
    return value(l, i);
  }

  std::string value(const std::string& l, size_t i) {
    const char c = l[i];
    if (c == '"') {
      const size_t e = quoted_end(l, i);
      if (e == std::string::npos) return "an unterminated string";
      return only_comment(l, e) ? "" : "text after a string";
    }
    if (c == '[' || c == '{') return flow(l, i);
    if (std::strchr("&*!|>'%@`]},?:#", c) != nullptr)
      return std::string("a value starting with '") + c + "' (not used in r2d files)";
    // A plain scalar: up to a comment; no "key: value" inside it.
    for (size_t j = i; j < l.size(); ++j) {
      if (l[j] == '#' && l[j - 1] == ' ') break;
      if (l[j] == ':' && (j + 1 == l.size() || l[j + 1] == ' ')) return "a ': ' inside a value";
      if (std::strchr("[]{}\"", l[j]) != nullptr) return "a bracket or quote inside a plain value";
    }
    return "";
  }

  // A flow collection, possibly over several lines: brackets balanced and
  // matched, strings closed on their line, every ':' followed by a space or
  // the line's end, nothing but a comment after the closing bracket.
  std::string flow(const std::string& l, size_t i) {
    char* stack = stack_;
    int& depth = depth_;
    for (; i < l.size(); ++i) {
      const char c = l[i];
      if (c == '"') {
        const size_t e = quoted_end(l, i);
        if (e == std::string::npos) return "an unterminated string";
        i = e - 1;
      } else if (c == '[' || c == '{') {
        if (depth == 32) return "collections nested too deep";
        stack[depth++] = c == '[' ? ']' : '}';
      } else if (c == ']' || c == '}') {
        if (depth == 0 || stack[depth - 1] != c) return "unbalanced brackets";
        if (--depth == 0) return only_comment(l, i + 1) ? "" : "text after a collection";
      } else if (c == ':') {
        if (i + 1 < l.size() && l[i + 1] != ' ') return "a ':' not followed by a space";
      } else if (std::strchr("&*!|>'%@`#", c) != nullptr) {
        return std::string("'") + c + "' inside a collection (not used in r2d files)";
      }
    }
    return "";  // continues on the next line
  }

  static constexpr int kMaxLevels = 32;
  const std::string& t_;
  char stack_[32];
  int depth_ = 0;
  int levels_[kMaxLevels + 1];
  int n_levels_ = 0;
  bool expect_child_ = false;
  bool seen_start_ = false;
};

class Json {
 public:
  explicit Json(const std::string& t) : t_(t) {}
  std::string problem() {
    ws();
    if (!value(0)) return where();
    ws();
    if (i_ != t_.size()) {
      why_ = "text after the document";
      return where();
    }
    return "";
  }

 private:
  std::string where() const {
    int line = 1;
    for (size_t k = 0; k < i_ && k < t_.size(); ++k) line += t_[k] == '\n';
    return "line " + std::to_string(line) + ": " + why_;
  }
  bool fail(const char* why) {
    why_ = why;
    return false;
  }
  void ws() {
    while (i_ < t_.size() && std::strchr(" \t\r\n", t_[i_]) != nullptr && t_[i_] != '\0') ++i_;
  }
  bool lit(const char* w) {
    const size_t n = std::strlen(w);
    if (t_.compare(i_, n, w) != 0) return fail("not a JSON value");
    i_ += n;
    return true;
  }
  bool string() {
    ++i_;  // the opening quote
    while (i_ < t_.size()) {
      const char c = t_[i_++];
      if (c == '"') return true;
      if (static_cast<unsigned char>(c) < 0x20) return fail("a control character in a string");
      if (c == '\\') {
        if (i_ >= t_.size() || std::strchr("\"\\/bfnrtu", t_[i_]) == nullptr || t_[i_] == '\0')
          return fail("a bad escape in a string");
        if (t_[i_++] == 'u') {
          for (int k = 0; k < 4; ++k, ++i_)
            if (i_ >= t_.size() || !std::isxdigit(static_cast<unsigned char>(t_[i_])))
              return fail("a bad \\u escape");
        }
      }
    }
    return fail("an unterminated string");
  }
  bool number() {
    const size_t start = i_;
    if (t_[i_] == '-') ++i_;
    auto digits = [&] {
      const size_t d = i_;
      while (i_ < t_.size() && std::isdigit(static_cast<unsigned char>(t_[i_]))) ++i_;
      return i_ > d;
    };
    if (!digits()) return fail("a malformed number");
    if (i_ < t_.size() && t_[i_] == '.' && (++i_, !digits())) return fail("a malformed number");
    if (i_ < t_.size() && (t_[i_] == 'e' || t_[i_] == 'E')) {
      ++i_;
      if (i_ < t_.size() && (t_[i_] == '+' || t_[i_] == '-')) ++i_;
      if (!digits()) return fail("a malformed number");
    }
    return i_ > start;
  }
  bool value(int depth) {
    if (depth > 32) return fail("nested more than 32 deep");
    if (i_ >= t_.size()) return fail("the document ends early");
    const char c = t_[i_];
    if (c == '"') return string();
    if (c == '{' || c == '[') {
      const char close = c == '{' ? '}' : ']';
      ++i_;
      ws();
      if (i_ < t_.size() && t_[i_] == close) return ++i_, true;
      for (;;) {
        ws();
        if (c == '{') {
          if (i_ >= t_.size() || t_[i_] != '"') return fail("an object key that is not a string");
          if (!string()) return false;
          ws();
          if (i_ >= t_.size() || t_[i_] != ':') return fail("a ':' missing after a key");
          ++i_;
          ws();
        }
        if (!value(depth + 1)) return false;
        ws();
        if (i_ < t_.size() && t_[i_] == ',') {
          ++i_;
          continue;
        }
        if (i_ < t_.size() && t_[i_] == close) return ++i_, true;
        return fail("a ',' or closing bracket missing");
      }
    }
    if (c == 't') return lit("true");
    if (c == 'f') return lit("false");
    if (c == 'n') return lit("null");
    if (c == '-' || std::isdigit(static_cast<unsigned char>(c))) return number();
    return fail("not a JSON value");
  }

  const std::string& t_;
  size_t i_ = 0;
  const char* why_ = "";
};

}  // namespace

std::string document_problem(const std::string& text) {
  size_t i = 0;
  while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  if (i < text.size() && text[i] == '{') return Json(text).problem();
  return YamlLines(text).problem();
}

}  // namespace r2d
