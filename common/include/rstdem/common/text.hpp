#pragma once
// Small text helpers shared by the writers (VTK .pvd XML, report HTML).
#include <string>

namespace rstdem {

/// Escapes &, <, > and " for XML/HTML text and attribute values.
std::string markup_escape(const std::string& s);

}  // namespace rstdem
