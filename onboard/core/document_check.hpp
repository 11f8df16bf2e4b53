// Checks that a configuration or model document has the plain shape r2d's
// files use, before OpenCV's FileStorage parses it. OpenCV 4.6's YAML parser
// loops forever on some small malformed documents (fuzzing found
// "%YAML:1.\n m:5\nc-Y-\n"), and a loader that hangs is as bad as one that
// crashes; so only the subset below reaches it:
//   YAML: an optional first line "%YAML:1.x", one "---" line, blank lines and
//         comments, and lines of (indent, spaces only) "key: value", "key:",
//         "- value" or "- key: value"; a value is a number or bare word, a
//         double-quoted string, or a one-line [ ... ] / { ... } collection.
//         No anchors, aliases, tags, block scalars or single quotes.
//   JSON: well-formed JSON (RFC 8259) nested at most 32 deep.
#pragma once

#include <string>

namespace r2d {

// "" if the document is in the subset, else "line N: why".
std::string document_problem(const std::string& text);

}  // namespace r2d
