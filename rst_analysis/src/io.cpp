#include "rstdem/rst_analysis/io.hpp"

#include <algorithm>
#include <charconv>
#include <string_view>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "rstdem/common/error.hpp"
#include "rstdem/common/text.hpp"

namespace rstdem::rst {
namespace fs = std::filesystem;

const char* step_name(Step s) {
  switch (s) {
    case Step::preshear: return "preshear";
    case Step::shear_back: return "shear_back";
    case Step::consolidation: return "consolidation";
    case Step::shear: return "shear";
    case Step::other: return "other";
  }
  return "other";
}

std::optional<Step> parse_step(const std::string& n) {
  for (Step s : {Step::preshear, Step::shear_back, Step::consolidation, Step::shear, Step::other})
    if (n == step_name(s)) return s;
  return std::nullopt;
}

namespace {

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), 0, "", "cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t pos = 0;
  while (pos < text.size()) {
    auto e = text.find('\n', pos);
    if (e == std::string::npos) e = text.size();
    std::string l = text.substr(pos, e - pos);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    lines.push_back(std::move(l));
    pos = e + 1;
  }
  return lines;
}

// Lines as views into `text` (no per-line allocation: the export reader is the hot path of a 1000-file run).
std::vector<std::string_view> split_line_views(const std::string& text) {
  std::vector<std::string_view> lines;
  lines.reserve(text.size() / 48 + 1);
  std::size_t pos = 0;
  while (pos < text.size()) {
    auto e = text.find('\n', pos);
    if (e == std::string::npos) e = text.size();
    std::size_t len = e - pos;
    if (len > 0 && text[pos + len - 1] == '\r') --len;
    lines.emplace_back(text.data() + pos, len);
    pos = e + 1;
  }
  return lines;
}

// Physical quantities whose unit is part of the column/key name. A name with a known base but another unit
// (sigma_kPa) is rejected instead of being read as if it were SI.
struct UnitName {
  const char* base;
  const char* si;
};
constexpr UnitName kUnitNames[] = {
    {"time", "time_s"},          {"sigma", "sigma_Pa"},
    {"tau", "tau_Pa"},           {"displacement", "displacement_m"},
    {"lid_height", "lid_height_m"}, {"sigma_pre", "sigma_pre_Pa"},
    {"sigma_sh", "sigma_sh_Pa"}, {"tau_pre", "tau_pre_Pa"},
    {"tau_sh", "tau_sh_Pa"},     {"consolidation_time", "consolidation_time_h"},
    {"consolidation_stress", "consolidation_stress_Pa"}, {"bulk_density", "bulk_density_kg_m3"},
    {"cell_area", "cell_area_m2"}, {"moisture", "moisture_wt_pct"}};

// Returns the SI name when `name` is a known quantity with a wrong unit suffix: the longest known base that
// prefixes `name`, followed by a single token (the unit) that is not the SI one.
std::optional<std::string> wrong_unit(const std::string& name) {
  for (const auto& u : kUnitNames)
    if (name == u.si) return std::nullopt;
  const UnitName* best = nullptr;
  for (const auto& u : kUnitNames) {
    const std::string base = u.base;
    if ((name == base || name.rfind(base + "_", 0) == 0) && (!best || base.size() > std::string(best->base).size()))
      best = &u;
  }
  if (!best) return std::nullopt;
  const std::string base = best->base;
  if (name == base) return std::string(best->si);
  const std::string rest = name.substr(base.size() + 1);
  if (rest.find('_') == std::string::npos) return std::string(best->si);
  return std::nullopt;
}

void check_unit(const std::string& name, const std::string& file, long line) {
  if (auto si = wrong_unit(name))
    throw InputError(file, line, name, "unit not accepted: expected '" + *si + "' (SI units: Pa, s, m, h for storage time)");
}

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  if (std::string(buf) == "-0" || std::string(buf).find_first_not_of("-0.") == std::string::npos) {
    std::snprintf(buf, sizeof buf, "%.*f", decimals, 0.0);  // no "-0.00"
  }
  return buf;
}
std::string shortest(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}
}  // namespace

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') cur += '"', ++i;
        else quoted = false;
      } else {
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(trim(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(trim(cur));
  return out;
}

std::string csv_escape(const std::string& f) {
  if (f.find_first_of(",\"\n") == std::string::npos) return f;
  std::string s = "\"";
  for (char c : f) s += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return s + "\"";
}

// ------------------------------------------------------------------------------------------ raw export
Trial read_export(const fs::path& path) {
  const std::string file = path.string();
  const std::string text = read_text(path);
  const auto lines = split_line_views(text);
  if (trim(text).empty()) throw InputError(file, 1, "format", "empty file");

  Trial t;
  t.source_file = file;
  std::map<std::string, std::pair<std::string, long>> kv;  // key -> (value, line)
  std::vector<std::string> key_order;
  std::size_t li = 0;
  for (; li < lines.size(); ++li) {
    const std::string l = trim(std::string(lines[li]));
    if (l.empty()) continue;
    if (l[0] != '#') break;
    const auto eq = l.find('=');
    if (eq == std::string::npos) continue;  // free comment line
    const std::string key = trim(l.substr(1, eq - 1)), value = trim(l.substr(eq + 1));
    const long ln = static_cast<long>(li) + 1;
    check_unit(key, file, ln);
    if (kv.count(key)) throw InputError(file, ln, key, "header key given twice");
    kv[key] = {value, ln};
    key_order.push_back(key);
  }
  const long header_line = static_cast<long>(li) + 1;
  auto fmt = kv.find("format");
  if (fmt == kv.end())
    throw InputError(file, 1, "format", std::string("missing '# format = ") + kExportFormat + "' header line");
  if (fmt->second.first != kExportFormat)
    throw InputError(file, fmt->second.second, "format",
                     "'" + fmt->second.first + "' is not a supported format (expected '" + kExportFormat + "')");
  auto take = [&](const std::string& key) -> std::optional<std::pair<std::string, long>> {
    auto it = kv.find(key);
    if (it == kv.end()) return std::nullopt;
    return it->second;
  };
  auto need = [&](const std::string& key) {
    auto v = take(key);
    if (!v) throw InputError(file, header_line, key, "missing header line '# " + key + " = ...'");
    return *v;
  };
  auto num = [&](const std::pair<std::string, long>& v, const std::string& key) {
    return parse_double(v.first, file, v.second, key);
  };
  auto& m = t.meta;
  m.test_id = need("test_id").first;
  if (m.test_id.empty()) throw InputError(file, need("test_id").second, "test_id", "empty test id");
  if (auto v = take("sample")) m.sample = v->first;
  const auto proc = need("procedure");
  m.procedure = proc.first;
  if (m.procedure != "yield_locus" && m.procedure != "time_consolidation")
    throw InputError(file, proc.second, "procedure", "'" + m.procedure + "' is neither 'yield_locus' nor 'time_consolidation'");
  const auto rep = need("replicate");
  m.replicate = static_cast<int>(parse_long(rep.first, file, rep.second, "replicate"));
  if (m.replicate < 1) throw InputError(file, rep.second, "replicate", "replicate numbers start at 1");
  m.sigma_pre_Pa = num(need("sigma_pre_Pa"), "sigma_pre_Pa");
  m.sigma_sh_Pa = num(need("sigma_sh_Pa"), "sigma_sh_Pa");
  if (!(m.sigma_pre_Pa > 0.0)) throw InputError(file, need("sigma_pre_Pa").second, "sigma_pre_Pa", "must be > 0");
  if (!(m.sigma_sh_Pa > 0.0)) throw InputError(file, need("sigma_sh_Pa").second, "sigma_sh_Pa", "must be > 0");
  if (m.procedure == "time_consolidation") {
    const auto th = need("consolidation_time_h");
    m.consolidation_time_h = num(th, "consolidation_time_h");
    if (!(m.consolidation_time_h > 0.0))
      throw InputError(file, th.second, "consolidation_time_h", "time_consolidation needs a storage time > 0 h");
    m.consolidation_stress_Pa = num(need("consolidation_stress_Pa"), "consolidation_stress_Pa");
  } else if (auto th = take("consolidation_time_h")) {
    m.consolidation_time_h = num(*th, "consolidation_time_h");
    if (m.consolidation_time_h != 0.0)
      throw InputError(file, th->second, "consolidation_time_h", "a yield_locus trial has no storage time (0 h)");
  }
  if (m.procedure != "time_consolidation")
    if (auto v = take("consolidation_stress_Pa")) m.consolidation_stress_Pa = num(*v, "consolidation_stress_Pa");
  if (auto v = take("bulk_density_kg_m3")) m.bulk_density_kg_m3 = num(*v, "bulk_density_kg_m3");
  if (auto v = take("moisture_wt_pct")) {
    m.moisture_wt_pct = num(*v, "moisture_wt_pct");
    if (!(*m.moisture_wt_pct >= 0.0))
      throw InputError(file, v->second, "moisture_wt_pct", "moisture content must be >= 0 wt%");
  }
  if (auto v = take("cell")) m.cell = v->first;
  if (auto v = take("cell_area_m2")) m.cell_area_m2 = num(*v, "cell_area_m2");
  if (auto v = take("synthetic")) {
    const std::string& s = v->first;
    m.synthetic = s.rfind("true", 0) == 0;
    if (!m.synthetic && s.rfind("false", 0) != 0)
      throw InputError(file, v->second, "synthetic", "expected 'true ...' or 'false'");
    m.synthetic_note = m.synthetic ? trim(s.substr(4)) : trim(s.substr(5));
  }
  if (auto v = take("reference_table")) m.reference_table = v->first;
  static const std::set<std::string> known = {"format", "test_id", "sample", "procedure", "replicate", "sigma_pre_Pa",
                                              "sigma_sh_Pa", "consolidation_time_h", "consolidation_stress_Pa",
                                              "bulk_density_kg_m3", "moisture_wt_pct", "cell", "cell_area_m2", "synthetic",
                                              "reference_table"};
  for (const auto& k : key_order)
    if (!known.count(k)) m.extra.emplace_back(k, kv[k].first);

  // Column header.
  if (li >= lines.size()) throw InputError(file, header_line, "time_s", "no column header row after the '#' lines");
  if (lines[li].find(';') != std::string_view::npos)
    throw InputError(file, header_line, "separator", "';' found: columns must be separated by ',' (decimal point '.')");
  const auto cols = split_csv_line(std::string(lines[li]));
  for (const auto& c : cols) check_unit(c, file, header_line);
  auto col = [&](const std::string& name, bool required) -> int {
    const auto it = std::find(cols.begin(), cols.end(), name);
    if (it == cols.end()) {
      if (required) throw InputError(file, header_line, name, "required column '" + name + "' missing");
      return -1;
    }
    return static_cast<int>(it - cols.begin());
  };
  const int c_time = col("time_s", true), c_step = col("step", true), c_sigma = col("sigma_Pa", true),
            c_tau = col("tau_Pa", true), c_disp = col("displacement_m", false), c_lid = col("lid_height_m", false);
  auto& cv = t.curve;
  const std::size_t n_expected = lines.size() - li;
  cv.time_s.reserve(n_expected), cv.sigma_Pa.reserve(n_expected), cv.tau_Pa.reserve(n_expected), cv.step.reserve(n_expected);
  // Fast path per row: split into string_views and from_chars; anything unusual (quotes, count mismatch, a value
  // from_chars refuses) goes through the general code, which produces the located error message.
  std::vector<std::string_view> fv(cols.size());
  std::vector<std::string> f;
  auto number = [&](std::string_view v, long ln, const char* field) {
    while (!v.empty() && (v.front() == ' ' || v.front() == '\t')) v.remove_prefix(1);
    while (!v.empty() && (v.back() == ' ' || v.back() == '\t')) v.remove_suffix(1);
    double x = 0.0;
    const auto [ptr, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
    if (v.empty() || ec != std::errc() || ptr != v.data() + v.size() || !std::isfinite(x) || v.front() == '+')
      return parse_double(std::string(v), file, ln, field);  // throws with file, line and field
    return x;
  };
  for (++li; li < lines.size(); ++li) {
    const long ln = static_cast<long>(li) + 1;
    const std::string_view row = lines[li];
    if (row.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    std::size_t nf = 0, pos = 0;
    bool simple = row.find('"') == std::string_view::npos;
    while (simple) {
      const auto comma = row.find(',', pos);
      if (nf == fv.size()) {
        simple = false;
        break;
      }
      fv[nf++] = row.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos);
      if (comma == std::string_view::npos) break;
      pos = comma + 1;
    }
    if (!simple || nf != cols.size()) {
      f = split_csv_line(std::string(lines[li]));
      if (f.size() != cols.size())
        throw InputError(file, ln, f.size() > cols.size() ? cols.back() : cols[std::min(f.size(), cols.size() - 1)],
                         "row has " + std::to_string(f.size()) + " fields, header has " + std::to_string(cols.size()) +
                             (f.size() > cols.size() ? " (a decimal comma splits a number? use '.')" : ""));
      for (std::size_t k = 0; k < f.size(); ++k) fv[k] = f[k];
    }
    const double time = number(fv[c_time], ln, "time_s");
    if (!cv.time_s.empty() && !(time > cv.time_s.back()))
      throw InputError(file, ln, "time_s", "time " + std::string(fv[c_time]) + " s is not after the previous sample (" +
                                               shortest(cv.time_s.back()) + " s): rows must be sorted by time");
    std::string_view sv = fv[c_step];
    while (!sv.empty() && sv.front() == ' ') sv.remove_prefix(1);
    while (!sv.empty() && sv.back() == ' ') sv.remove_suffix(1);
    const auto step = parse_step(std::string(sv));
    if (!step)
      throw InputError(file, ln, "step", "'" + std::string(sv) + "' is not one of preshear, shear_back, consolidation, shear, other");
    cv.time_s.push_back(time);
    cv.step.push_back(*step);
    cv.sigma_Pa.push_back(number(fv[c_sigma], ln, "sigma_Pa"));
    cv.tau_Pa.push_back(number(fv[c_tau], ln, "tau_Pa"));
    if (c_disp >= 0) cv.displacement_m.push_back(number(fv[c_disp], ln, "displacement_m"));
    if (c_lid >= 0) cv.lid_height_m.push_back(number(fv[c_lid], ln, "lid_height_m"));
  }
  if (cv.time_s.empty()) throw InputError(file, header_line + 1, "time_s", "no data rows");
  return t;
}

std::string format_export(const Trial& t) {
  const auto& m = t.meta;
  std::string s;
  s.reserve(64 * t.curve.size() + 1024);
  auto kv = [&](const std::string& k, const std::string& v) { s += "# " + k + " = " + v + "\n"; };
  kv("format", kExportFormat);
  if (m.synthetic) kv("synthetic", "true" + (m.synthetic_note.empty() ? std::string() : " " + m.synthetic_note));
  kv("test_id", m.test_id);
  if (!m.sample.empty()) kv("sample", m.sample);
  kv("procedure", m.procedure);
  kv("replicate", std::to_string(m.replicate));
  kv("sigma_pre_Pa", shortest(m.sigma_pre_Pa));
  kv("sigma_sh_Pa", shortest(m.sigma_sh_Pa));
  kv("consolidation_time_h", shortest(m.consolidation_time_h));
  if (m.consolidation_stress_Pa) kv("consolidation_stress_Pa", shortest(*m.consolidation_stress_Pa));
  if (m.bulk_density_kg_m3) kv("bulk_density_kg_m3", shortest(*m.bulk_density_kg_m3));
  if (m.moisture_wt_pct) kv("moisture_wt_pct", shortest(*m.moisture_wt_pct));
  if (!m.cell.empty()) kv("cell", m.cell);
  if (m.cell_area_m2) kv("cell_area_m2", shortest(*m.cell_area_m2));
  if (!m.reference_table.empty()) kv("reference_table", m.reference_table);
  for (const auto& [k, v] : m.extra) kv(k, v);
  const auto& c = t.curve;
  const bool disp = !c.displacement_m.empty(), lid = !c.lid_height_m.empty();
  s += "time_s,step,sigma_Pa,tau_Pa";
  if (disp) s += ",displacement_m";
  if (lid) s += ",lid_height_m";
  s += "\n";
  for (std::size_t i = 0; i < c.size(); ++i) {
    s += fixed(c.time_s[i], 3) + "," + step_name(c.step[i]) + "," + fixed(c.sigma_Pa[i], 2) + "," + fixed(c.tau_Pa[i], 2);
    if (disp) s += "," + fixed(c.displacement_m[i], 7);
    if (lid) s += "," + fixed(c.lid_height_m[i], 7);
    s += "\n";
  }
  return s;
}

void write_export(const fs::path& path, const Trial& t) {
  const auto& c = t.curve;
  if (c.sigma_Pa.size() != c.size() || c.tau_Pa.size() != c.size() || c.step.size() != c.size() ||
      (!c.displacement_m.empty() && c.displacement_m.size() != c.size()) ||
      (!c.lid_height_m.empty() && c.lid_height_m.size() != c.size()))
    throw std::invalid_argument("write_export: curve columns differ in length (" + t.meta.test_id + ")");
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path.string());
  out << format_export(t);
}

// ------------------------------------------------------------------------------------------ points table
std::vector<PointRow> read_points_table(const fs::path& path) {
  const std::string file = path.string();
  const auto lines = split_lines(read_text(path));
  std::size_t li = 0;
  while (li < lines.size() && (trim(lines[li]).empty() || trim(lines[li])[0] == '#')) ++li;
  if (li >= lines.size()) throw InputError(file, 1, "locus_id", "empty points table");
  const long hl = static_cast<long>(li) + 1;
  const auto cols = split_csv_line(lines[li]);
  for (const auto& c : cols) check_unit(c, file, hl);
  auto col = [&](const std::string& n, bool req) -> int {
    const auto it = std::find(cols.begin(), cols.end(), n);
    if (it == cols.end()) {
      if (req) throw InputError(file, hl, n, "required column '" + n + "' missing");
      return -1;
    }
    return static_cast<int>(it - cols.begin());
  };
  const int c_id = col("locus_id", true), c_t = col("consolidation_time_h", true), c_sp = col("sigma_pre_Pa", true),
            c_tp = col("tau_pre_Pa", true), c_ss = col("sigma_sh_Pa", true), c_ts = col("tau_sh_Pa", true),
            c_rep = col("replicate", false), c_tid = col("trial_id", false), c_w = col("moisture_wt_pct", false);
  std::vector<PointRow> rows;
  for (++li; li < lines.size(); ++li) {
    const long ln = static_cast<long>(li) + 1;
    if (trim(lines[li]).empty()) continue;
    const auto f = split_csv_line(lines[li]);
    if (f.size() != cols.size())
      throw InputError(file, ln, f.size() > cols.size() ? cols.back() : cols[std::min(f.size(), cols.size() - 1)],
                       "row has " + std::to_string(f.size()) + " fields, header has " + std::to_string(cols.size()) +
                           (f.size() > cols.size() ? " (a decimal comma splits a number? use '.')" : ""));
    PointRow r;
    r.line = ln;
    r.locus_id = f[c_id];
    if (r.locus_id.empty()) throw InputError(file, ln, "locus_id", "empty locus id");
    r.consolidation_time_h = parse_double(f[c_t], file, ln, "consolidation_time_h");
    r.sigma_pre_Pa = parse_double(f[c_sp], file, ln, "sigma_pre_Pa");
    r.tau_pre_Pa = parse_double(f[c_tp], file, ln, "tau_pre_Pa");
    r.sigma_sh_Pa = parse_double(f[c_ss], file, ln, "sigma_sh_Pa");
    r.tau_sh_Pa = parse_double(f[c_ts], file, ln, "tau_sh_Pa");
    if (r.consolidation_time_h < 0.0) throw InputError(file, ln, "consolidation_time_h", "negative storage time");
    if (!(r.sigma_pre_Pa > 0.0)) throw InputError(file, ln, "sigma_pre_Pa", "must be > 0");
    if (!(r.sigma_sh_Pa > 0.0)) throw InputError(file, ln, "sigma_sh_Pa", "must be > 0");
    if (c_rep >= 0 && !f[c_rep].empty()) r.replicate = static_cast<int>(parse_long(f[c_rep], file, ln, "replicate"));
    if (c_tid >= 0) r.trial_id = f[c_tid];
    if (c_w >= 0 && !f[c_w].empty()) {
      r.moisture_wt_pct = parse_double(f[c_w], file, ln, "moisture_wt_pct");
      if (!(*r.moisture_wt_pct >= 0.0)) throw InputError(file, ln, "moisture_wt_pct", "moisture content must be >= 0 wt%");
    }
    rows.push_back(std::move(r));
  }
  if (rows.empty()) throw InputError(file, hl + 1, "locus_id", "points table has no data rows");
  return rows;
}

// ------------------------------------------------------------------------------------------ RST-01.pc
std::vector<Trial> read_rst01(const fs::path& path, const Rst01Parameters& p) {
  const std::string file = path.string();
  const auto lines = split_lines(read_text(path));
  std::size_t li = 0;
  while (li < lines.size() && trim(lines[li]).empty()) ++li;
  if (li >= lines.size()) throw InputError(file, 1, "time", "empty file");
  // Header row: tab, comma, semicolon or space separated; column 1 time [s], columns 2..n force [N].
  auto split_ws = [](const std::string& l) {
    std::vector<std::string> out;
    std::string cur;
    for (char c : l) {
      if (c == '\t' || c == ' ' || c == ',' || c == ';') {
        if (!cur.empty()) out.push_back(cur), cur.clear();
      } else {
        cur += c;
      }
    }
    if (!cur.empty()) out.push_back(cur);
    return out;
  };
  const long hl = static_cast<long>(li) + 1;
  const auto header = split_ws(lines[li]);
  if (header.size() < 2) throw InputError(file, hl, "force", "RST-01.pc layout needs a time column and >= 1 force column");
  const std::size_t n_force = header.size() - 1;
  if (p.sigma_sh_Pa.size() != n_force)
    throw InputError(file, hl, "sigma_sh_Pa", "RST-01.pc file has " + std::to_string(n_force) +
                                                  " force column(s); give as many normal stresses (--rst01-sigma-sh-Pa)");
  std::vector<Trial> trials(n_force);
  const double factor = p.lo_m / (p.li_m * p.area_m2);  // tau = F lo / (li A) (§3)
  for (std::size_t k = 0; k < n_force; ++k) {
    auto& m = trials[k].meta;
    m.test_id = path.stem().string() + "_" + header[k + 1];
    m.procedure = "yield_locus";
    m.replicate = 1;
    m.sigma_sh_Pa = p.sigma_sh_Pa[k];
    m.sigma_pre_Pa = p.sigma_sh_Pa[k];  // no preshear in this layout; the set point is the only stress known
    m.cell = "RST-01.pc (A = " + shortest(p.area_m2) + " m2, li = " + shortest(p.li_m) + " m, lo = " + shortest(p.lo_m) + " m)";
    m.cell_area_m2 = p.area_m2;
    trials[k].source_file = file;
  }
  for (++li; li < lines.size(); ++li) {
    const long ln = static_cast<long>(li) + 1;
    if (trim(lines[li]).empty()) continue;
    const auto f = split_ws(lines[li]);
    if (f.size() != header.size())
      throw InputError(file, ln, f.size() > header.size() ? header.back() : header[std::min(f.size(), header.size() - 1)],
                       "row has " + std::to_string(f.size()) + " fields, header has " + std::to_string(header.size()));
    const double time = parse_double(f[0], file, ln, header[0]);
    for (std::size_t k = 0; k < n_force; ++k) {
      auto& c = trials[k].curve;
      if (!c.time_s.empty() && !(time > c.time_s.back()))
        throw InputError(file, ln, header[0], "time is not increasing: rows must be sorted by time");
      c.time_s.push_back(time);
      c.step.push_back(Step::shear);
      c.sigma_Pa.push_back(p.sigma_sh_Pa[k]);
      c.tau_Pa.push_back(parse_double(f[k + 1], file, ln, header[k + 1]) * factor);
      c.displacement_m.push_back(time * p.velocity_mm_min / 60.0 * 1e-3);  // displacement = t v / 60 (§3)
    }
  }
  if (trials[0].curve.time_s.empty()) throw InputError(file, hl + 1, header[0], "no data rows");
  return trials;
}

// ------------------------------------------------------------------------------------------ detection
InputKind detect_input_kind(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), 0, "", "cannot open file");
  std::string line;
  long ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    const std::string l = trim(line);
    if (l.empty()) continue;
    if (l[0] == '#') {
      const auto eq = l.find('=');
      if (eq != std::string::npos && trim(l.substr(1, eq - 1)) == "format") return InputKind::raw_export;
      continue;
    }
    const auto cols = split_csv_line(l);
    if (std::find(cols.begin(), cols.end(), "locus_id") != cols.end()) return InputKind::points_table;
    if (std::find(cols.begin(), cols.end(), "time_s") != cols.end() &&
        std::find(cols.begin(), cols.end(), "step") != cols.end())
      throw InputError(path.string(), 1, "format", std::string("export without '# format = ") + kExportFormat + "' line");
    std::string lower = l;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
    if (lower.rfind("time", 0) == 0 || lower.rfind("t", 0) == 0) return InputKind::rst01;
    break;
  }
  if (ln == 0 || in.eof()) {
    if (ln == 0) throw InputError(path.string(), 1, "format", "empty file");
  }
  throw InputError(path.string(), ln, "format",
                   "not a recognised input: expected a raw export ('# format = ...'), a points table (locus_id,...) "
                   "or an RST-01.pc time series (time column first)");
}

std::vector<fs::path> expand_inputs(const std::vector<fs::path>& inputs) {
  std::vector<fs::path> out;
  for (const auto& in : inputs) {
    if (fs::is_directory(in)) {
      std::vector<fs::path> found;
      for (const auto& e : fs::recursive_directory_iterator(in))
        if (e.is_regular_file() && e.path().extension() == ".csv") found.push_back(e.path());
      std::sort(found.begin(), found.end());
      if (found.empty()) throw InputError(in.string(), 0, "", "folder contains no *.csv files");
      out.insert(out.end(), found.begin(), found.end());
    } else if (fs::is_regular_file(in)) {
      out.push_back(in);
    } else {
      throw InputError(in.string(), 0, "", "no such file or folder");
    }
  }
  std::vector<fs::path> unique;
  std::set<std::string> seen;
  for (const auto& p : out)
    if (seen.insert(fs::weakly_canonical(p).string()).second) unique.push_back(p);
  return unique;
}

}  // namespace rstdem::rst
