// Building blocks of the HTML report (html_page.hpp).
#include "html_page.hpp"

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "rstdem/common/text.hpp"
#include "rstdem/rst_analysis/io.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace rstdem::pipeline::report {

std::string esc(const std::string& s) { return markup_escape(s); }

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = static_cast<unsigned char>(in[i]) << 16 | static_cast<unsigned char>(in[i + 1]) << 8 |
                       static_cast<unsigned char>(in[i + 2]);
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
  }
  if (i + 1 == in.size()) {
    const unsigned v = static_cast<unsigned char>(in[i]) << 16;
    out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const unsigned v = static_cast<unsigned char>(in[i]) << 16 | static_cast<unsigned char>(in[i + 1]) << 8;
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

std::string fmt(double v, int prec) {
  if (!std::isfinite(v)) return "–";
  std::ostringstream o;
  if (std::abs(v) >= 1000 && std::abs(v) < 1e9) {
    o << std::fixed << std::setprecision(0) << v;  // stresses in Pa: whole pascals, no exponent
  } else {
    o.precision(prec);
    o << v;
  }
  return o.str();
}
std::string jnum(const json& j, const char* k, int prec) {
  return j.is_object() && j.contains(k) && j[k].is_number() ? fmt(j[k].get<double>(), prec) : "–";
}
std::string jstr(const json& j, const char* k) {
  return j.is_object() && j.contains(k) && j[k].is_string() ? j[k].get<std::string>() : "–";
}
std::string with_ci(const json& q, const char* k, const std::string& ci) {
  if (!q.contains(k) || !q[k].is_object()) return "–";
  const json& e = q[k];
  std::string s = jnum(e, "mean");
  if (e.contains(ci) && e[ci].is_array() && e[ci].size() == 2 && e[ci][0].is_number() && e[ci][1].is_number())
    s += " [" + fmt(e[ci][0].get<double>()) + ", " + fmt(e[ci][1].get<double>()) + "]";
  return s;
}
std::string warnings(const json& j) {
  std::string s;
  for (const auto& w : j.value("warnings", json::array()))
    if (w.is_string()) s += (s.empty() ? "" : "; ") + w.get<std::string>();
  return s;
}

std::vector<std::map<std::string, std::string>> read_csv_rows(const fs::path& f) {
  std::ifstream in(f);
  if (!in) throw std::runtime_error("cannot open " + f.string());
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto cells = rst::split_csv_line(line);
    if (header.empty()) {
      header = cells;
      continue;
    }
    std::map<std::string, std::string> r;
    for (std::size_t k = 0; k < header.size(); ++k) r[header[k]] = k < cells.size() ? cells[k] : "";
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string num(const json& v, int prec) {
  if (!v.is_number()) return "–";
  std::ostringstream os;
  os.precision(prec);
  os << v.get<double>();
  return os.str();
}

void Page::section(const std::string& id, const std::string& title) {
  body << "<section id=\"" << id << "\">\n<h2>" << esc(title) << "</h2>\n";
  current_ = title;
}
void Page::no_data(const std::string& what) {
  body << "<p class=\"nodata\">No data yet: " << esc(what) << "</p>\n";
  missing.push_back(current_);
}
void Page::error(const std::string& what, const std::exception& e) {
  body << "<p class=\"error\">" << esc(what) << ": " << esc(e.what()) << "</p>\n";
  std::cerr << "rstdem report: " << what << ": " << e.what() << "\n";
}
void Page::figure(RenderRequest r, const std::string& caption, const viz::FigureOptions& opt) {
  r.opt.width = opt.width;
  r.opt.height = opt.height;
  try {
    const viz::Figure f = render_figure(r);
    const fs::path tmp = fs::temp_directory_path() / ("rstdem_report_" + std::to_string(::getpid()) + "_" +
                                                      std::to_string(figures) + ".png");
    f.save(tmp);
    std::ifstream png(tmp, std::ios::binary);
    std::stringstream ss;
    ss << png.rdbuf();
    fs::remove(tmp);
    body << "<figure><img alt=\"" << esc(r.kind) << "\" data-kind=\"" << esc(r.kind) << "\" width=\"" << f.image.width
         << "\" height=\"" << f.image.height << "\" src=\"data:image/png;base64," << base64(ss.str())
         << "\"><figcaption>" << esc(caption) << "</figcaption></figure>\n";
    ++figures;
  } catch (const std::exception& e) {
    error("figure " + r.kind + " could not be rendered", e);
  }
}
void Page::paragraph(const std::string& text, const std::string& cls) {
  body << "<p" << (cls.empty() ? "" : " class=\"" + cls + "\"") << ">" << esc(text) << "</p>\n";
}
void Page::table(const std::string& cls, const std::vector<std::string>& head,
                 const std::vector<std::vector<std::string>>& rows) {
  body << "<table class=\"" << cls << "\"><thead><tr>";
  for (const auto& x : head) body << "<th>" << esc(x) << "</th>";
  body << "</tr></thead><tbody>\n";
  for (const auto& r : rows) {
    body << "<tr>";
    for (const auto& c : r) body << "<td>" << esc(c) << "</td>";
    body << "</tr>\n";
  }
  body << "</tbody></table>\n";
}

const char* const kStyle = R"css(
body { font-family: "DejaVu Sans", Arial, sans-serif; max-width: 1100px; margin: 2em auto; color: #111; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 1em 0; font-size: .9em; }
th, td { border: 1px solid #bbb; padding: .25em .5em; text-align: right; }
th { background: #eee; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1em 0; } img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #444; }
.nodata { color: #8a5a00; background: #fff6e0; padding: .5em; }
.error { color: #a00; background: #fee; padding: .5em; }
.fail { color: #a00; font-weight: bold; }
)css";

const char* const kScript = R"js(
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.every(function (i) { return i.complete && i.naturalWidth > 0; });
  document.body.dataset.imagesLoaded = ok ? 'all' : 'broken';
  document.body.dataset.imageCount = String(imgs.length);
  document.body.dataset.tableCount = String(document.getElementsByTagName('table').length);
});
)js";


}  // namespace rstdem::pipeline::report
