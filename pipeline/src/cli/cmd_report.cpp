// rstdem report --in DIR [--out DIR/report.html]: the options of write_report (report/html_report.hpp).
#include <iostream>

#include <boost/program_options.hpp>

#include "rstdem/pipeline/report/html_report.hpp"

namespace rstdem::pipeline {

int cmd_report(int argc, char** argv) {
  namespace po = boost::program_options;
  std::string in_s, out_s;
  std::vector<std::string> model_curves;
  ReportOptions r;
  po::options_description opts("rstdem report --in DIR [--out DIR/report.html]: self-contained HTML report\noptions");
  opts.add_options()("help,h", "this help")("in", po::value(&in_s)->required(),
                                            "results folder (summary.json, points.csv, qc.csv, comparison.csv, "
                                            "contour.json, particle frames; any subset)")(
      "out", po::value(&out_s), "output HTML (default DIR/report.html)")(
      "model-curves", po::value(&model_curves)->multitoken(), "replayed export CSVs to overlay on the shear curves")(
      "max-curves", po::value(&r.max_curves)->default_value(6), "measured shear curves shown (from summary inputs)")(
      "ci", po::value(&r.ci_key)->default_value("ci80"), "confidence interval shown: ci80 | ci95")(
      "width", po::value(&r.figure.width)->default_value(1600), "figure width (px)")(
      "height", po::value(&r.figure.height)->default_value(1200), "figure height (px)");
  po::variables_map vm;
  po::store(po::parse_command_line(argc, argv, opts), vm);
  if (vm.count("help")) {
    std::cout << opts << "\nSections and inputs: docs/viz.md, \"Report\".\n";
    return 0;
  }
  po::notify(vm);
  r.dir = in_s;
  r.out = out_s;
  r.model_curves.assign(model_curves.begin(), model_curves.end());
  const ReportResult w = write_report(r);
  std::cout << "wrote " << w.file.string() << " (" << w.figures << " figures; "
            << (w.sections_without_data.empty() ? std::string("all sections have data")
                                                : std::to_string(w.sections_without_data.size()) + " sections without data")
            << ")\n";
  return 0;
}

}  // namespace rstdem::pipeline
