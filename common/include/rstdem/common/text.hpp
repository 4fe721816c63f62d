#pragma once
// Small text helpers shared by the writers (VTK .pvd XML, report HTML) and the run stores (ids, overrides).
#include <cstdint>
#include <string>
#include <string_view>

namespace rstdem {

/// Escapes &, <, > and " for XML/HTML text and attribute values.
std::string markup_escape(const std::string& s);

/// Shortest text that reads back to the same double (0.2, not 0.20000000000000001): exact and readable.
std::string shortest_number(double v);

/// 64-bit FNV-1a hash: stable run ids and content fingerprints (not cryptographic).
std::uint64_t fnv1a_64(std::string_view text, std::uint64_t h = 1469598103934665603ull);

}  // namespace rstdem
