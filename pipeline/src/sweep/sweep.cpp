// Sweep runner (sweep.hpp, docs/sweep.md).
#include "rstdem/common/cores.hpp"
#include "rstdem/common/text.hpp"
#include "rstdem/pipeline/sweep/sweep.hpp"

#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include <nlohmann/json.hpp>

#include "rstdem/common/error.hpp"
#include "rstdem/common/h5.hpp"

namespace rstdem::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

constexpr const char* kFormat = "rstdem-sweep-1";
// Attributes of a run group that are not parameters (parameters are canonical keys, which contain a dot).
const std::set<std::string> kReserved = {"status", "error", "wall_time_s"};
constexpr const char* kConditionsDataset = "conditions";

// Doubles travel between ranks as their bit pattern: exact, and NaN/inf survive (JSON has no NaN).
std::uint64_t bits(double v) {
  std::uint64_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}
double from_bits(std::uint64_t u) {
  double v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}

json spec_to_json(const RunSpec& s) {
  json j = {{"id", s.run_id}, {"p", json::object()}, {"c", json::array()}};
  for (const auto& [k, v] : s.parameters) j["p"][k] = bits(v);
  for (const auto& c : s.conditions) {
    json cj = {bits(c.consolidation_time_h), bits(c.sigma_pre_Pa), bits(c.sigma_sh_Pa), bits(c.storage_stress_Pa)};
    if (c.moisture_wt_pct) cj.push_back(bits(*c.moisture_wt_pct));
    j["c"].push_back(cj);
  }
  return j;
}
RunSpec spec_from_json(const json& j) {
  RunSpec s;
  s.run_id = j.at("id").get<std::string>();
  for (const auto& [k, v] : j.at("p").items()) s.parameters[k] = from_bits(v.get<std::uint64_t>());
  for (const auto& cj : j.at("c")) {
    TestCondition c;
    c.consolidation_time_h = from_bits(cj[0].get<std::uint64_t>());
    c.sigma_pre_Pa = from_bits(cj[1].get<std::uint64_t>());
    c.sigma_sh_Pa = from_bits(cj[2].get<std::uint64_t>());
    c.storage_stress_Pa = from_bits(cj[3].get<std::uint64_t>());
    if (cj.size() > 4) c.moisture_wt_pct = from_bits(cj[4].get<std::uint64_t>());
    s.conditions.push_back(c);
  }
  return s;
}
json result_to_json(const RunResult& r, bool interrupted) {
  json j = {{"s", to_string(r.status)}, {"e", r.error}, {"w", bits(r.wall_time_s)}, {"o", json::object()}, {"i", interrupted}};
  for (const auto& [k, v] : r.outputs) j["o"][k] = bits(v);
  return j;
}
RunResult result_from_json(const json& j, bool* interrupted) {
  RunResult r;
  r.status = j.at("s").get<std::string>() == "ok" ? RunStatus::ok : RunStatus::failed;
  r.error = j.at("e").get<std::string>();
  r.wall_time_s = from_bits(j.at("w").get<std::uint64_t>());
  for (const auto& [k, v] : j.at("o").items()) r.outputs[k] = from_bits(v.get<std::uint64_t>());
  *interrupted = j.at("i").get<bool>();
  return r;
}

bool raised(const std::atomic<bool>* flag) { return flag && flag->load(); }

// Runs one task, timing it and turning exceptions into failed results. `interrupted` is set when the task threw
// because the sweep is being stopped (e.g. a DEM replay checkpointing on SIGINT): such a run is not a failure and
// is not stored, so the next invocation runs (or resumes) it.
RunResult run_one(const SweepTask& task, const RunSpec& spec, const std::atomic<bool>* interrupt, bool* interrupted) {
  *interrupted = false;
  const auto t0 = Clock::now();
  RunResult r;
  try {
    r = task(spec);
  } catch (const std::exception& e) {
    if (raised(interrupt)) *interrupted = true;
    r = RunResult{};
    r.status = RunStatus::failed;
    r.error = e.what();
  } catch (...) {
    if (raised(interrupt)) *interrupted = true;
    r = RunResult{};
    r.status = RunStatus::failed;
    r.error = "unknown exception";
  }
  if (r.status == RunStatus::failed && r.error.empty()) r.error = "task reported failure without a message";
  for (const auto& [name, v] : r.outputs)
    if (name.empty() || name.find('/') != std::string::npos || name == kConditionsDataset || name == ".") {
      r.status = RunStatus::failed;
      r.error = "invalid output name '" + name + "'";
      r.outputs.clear();
      break;
    }
  r.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

// --- the store --------------------------------------------------------------------------------------------

herr_t collect_attr_name(hid_t, const char* name, const H5A_info_t*, void* out) {
  static_cast<std::vector<std::string>*>(out)->emplace_back(name);
  return 0;
}

std::vector<std::string> attr_names(hid_t obj) {
  std::vector<std::string> names;
  hsize_t idx = 0;
  if (H5Aiterate2(obj, H5_INDEX_NAME, H5_ITER_INC, &idx, collect_attr_name, &names) < 0)
    throw std::runtime_error("HDF5: cannot list attributes");
  return names;
}

struct StoredRun {
  RunResult result;
  ParameterSet parameters;
};

std::map<std::string, StoredRun> read_runs(hid_t file) {
  std::map<std::string, StoredRun> runs;
  if (!h5::exists(file, "runs")) return runs;
  h5::Handle g = h5::open_group(file, "runs");
  for (const auto& id : h5::list_children(g)) {
    h5::Handle r = h5::open_group(g, id);
    StoredRun s;
    // A group without a status attribute was being written when the process died; it counts as not run.
    if (!h5::has_attr(r, "status")) continue;
    s.result.status = h5::attr_string(r, "status") == "ok" ? RunStatus::ok : RunStatus::failed;
    if (h5::has_attr(r, "error")) s.result.error = h5::attr_string(r, "error");
    if (h5::has_attr(r, "wall_time_s")) s.result.wall_time_s = h5::attr_double(r, "wall_time_s");
    for (const auto& a : attr_names(r))
      if (!kReserved.count(a)) s.parameters[a] = h5::attr_double(r, a);
    for (const auto& d : h5::list_children(r)) {
      if (d == kConditionsDataset) continue;
      const auto v = h5::read_doubles(r, d);
      if (v.size() == 1) s.result.outputs[d] = v[0];
    }
    runs[id] = std::move(s);
  }
  return runs;
}

// Writes one run and flushes, so that a kill loses at most the runs in flight. The status attribute is written
// last: a group that lacks it (interrupted write) is treated as absent on restart.
void write_run(hid_t file, const RunSpec& spec, const RunResult& r) {
  h5::Handle runs = h5::require_group(file, "runs");
  if (h5::exists(runs, spec.run_id) && H5Ldelete(runs, spec.run_id.c_str(), H5P_DEFAULT) < 0)
    throw std::runtime_error("HDF5: cannot replace run " + spec.run_id);
  h5::Handle g = h5::require_group(runs, spec.run_id);
  for (const auto& [k, v] : spec.parameters) h5::set_attr(g, k, v);
  std::vector<std::string> labels;
  for (const auto& c : spec.conditions) labels.push_back(c.label());
  if (!labels.empty()) h5::write(g, kConditionsDataset, labels);
  for (const auto& [name, v] : r.outputs) h5::write(g, name, std::vector<double>{v});
  h5::set_attr(g, "wall_time_s", r.wall_time_s);
  if (r.status == RunStatus::failed) h5::set_attr(g, "error", r.error);
  h5::set_attr(g, "status", std::string(to_string(r.status)));
  H5Fflush(file, H5F_SCOPE_GLOBAL);
}

h5::Handle open_store(const fs::path& path, const std::string& task_description) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  const bool existed = fs::exists(path);
  h5::Handle f = h5::open_or_create_file(path);
  if (!existed) {
    h5::set_attr(f, "format", std::string(kFormat));
    h5::set_attr(f, "task", task_description);
    H5Fflush(f, H5F_SCOPE_GLOBAL);
  } else {
    const std::string stored = h5::has_attr(f, "task") ? h5::attr_string(f, "task") : "";
    if (stored != task_description)
      throw std::runtime_error(path.string() + " was written by task '" + stored + "', not '" + task_description +
                               "'; use another output folder");
  }
  return f;
}

// --- progress ---------------------------------------------------------------------------------------------

std::string hms(double s) {
  if (!(s >= 0) || s > 1e8) return "--:--";
  const long t = static_cast<long>(s + 0.5);
  char b[32];
  if (t >= 3600)
    std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else
    std::snprintf(b, sizeof b, "%ld:%02ld", t / 60, t % 60);
  return b;
}

// done/total, failed, elapsed, ETA on stderr. On a TTY the line is rewritten at most 4x a second; otherwise
// (logs, Slurm output files) a new line is printed only every 10 % of the work or every minute.
class Progress {
 public:
  Progress(bool enabled, std::size_t total, std::size_t done_before, std::size_t failed_before, std::size_t to_run)
      : enabled_(enabled && to_run > 0), tty_(isatty(2) == 1), total_(total), done_(done_before), failed_(failed_before),
        to_run_(to_run), start_(Clock::now()), last_(start_ - std::chrono::hours(1)) {}
  void finished(bool failed) {
    ++done_;
    ++now_;
    if (failed) ++failed_;
    print(now_ == to_run_);
  }
  void close() {
    if (enabled_ && tty_ && printed_) std::fputc('\n', stderr);
  }

 private:
  void print(bool last) {
    if (!enabled_) return;
    const auto t = Clock::now();
    const double since = std::chrono::duration<double>(t - last_).count();
    if (tty_) {
      if (!last && since < 0.25) return;
    } else {
      const std::size_t step = std::max<std::size_t>(1, to_run_ / 10);
      if (!last && now_ % step != 0 && since < 60) return;
    }
    last_ = t;
    const double el = std::chrono::duration<double>(t - start_).count();
    const double eta = el / static_cast<double>(now_) * static_cast<double>(to_run_ - now_);
    std::fprintf(stderr, "%ssweep: %zu/%zu done, %zu failed, elapsed %s, ETA %s%s", tty_ ? "\r" : "", done_, total_,
                 failed_, hms(el).c_str(), last ? "0:00" : hms(eta).c_str(), tty_ ? "   " : "\n");
    std::fflush(stderr);
    printed_ = true;
  }
  bool enabled_, tty_;
  std::size_t total_, done_, failed_, to_run_, now_ = 0;
  Clock::time_point start_, last_;
  bool printed_ = false;
};

// --- execution ----------------------------------------------------------------------------------------------

struct Pending {
  std::vector<const RunSpec*> todo;  // sorted by run_id: the order runs start in, not a result order
  std::size_t done_before = 0, failed_before = 0;
};

Pending plan_pending(const SweepPlan& plan, const std::map<std::string, StoredRun>& stored, bool retry_failed) {
  Pending p;
  for (const auto& spec : plan.runs()) {
    const auto it = stored.find(spec.run_id);
    if (it != stored.end() && it->second.parameters != spec.parameters)
      throw std::runtime_error("store run " + spec.run_id + " has other parameters than the plan's run of that id");
    if (it != stored.end() && (it->second.result.status == RunStatus::ok || !retry_failed)) {
      ++p.done_before;
      if (it->second.result.status == RunStatus::failed) ++p.failed_before;
      continue;
    }
    p.todo.push_back(&spec);
  }
  std::sort(p.todo.begin(), p.todo.end(), [](const RunSpec* a, const RunSpec* b) { return a->run_id < b->run_id; });
  return p;
}

// Local pool: workers take the next index from an atomic counter (dynamic balancing); only this thread writes.
bool run_local(const Pending& pending, hid_t file, const SweepTask& task, const SweepOptions& opt, Progress& progress,
               std::size_t* computed) {
  const auto& todo = pending.todo;
  unsigned jobs = opt.jobs ? opt.jobs : available_cores();
  jobs = static_cast<unsigned>(std::min<std::size_t>(jobs, todo.size()));
  std::atomic<std::size_t> next{0};
  std::mutex m;
  std::condition_variable cv, cv_written;
  std::vector<char> written(todo.size(), 0);
  struct Done {
    std::size_t index;
    RunResult result;
    bool interrupted;
  };
  std::deque<Done> queue;
  unsigned exited = 0;
  bool stop_all = false;  // set when the writer fails; workers then stop taking runs
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < jobs; ++w)
    pool.emplace_back([&] {
      while (!raised(opt.interrupt)) {
        {
          std::lock_guard<std::mutex> lk(m);
          if (stop_all) break;
        }
        const std::size_t i = next.fetch_add(1);
        if (i >= todo.size()) break;
        bool intr = false;
        RunResult r = run_one(task, *todo[i], opt.interrupt, &intr);
        std::unique_lock<std::mutex> lk(m);
        queue.push_back({i, std::move(r), intr});
        cv.notify_one();
        // Take the next run only once this result is on disk: a finished run is never lost to a kill.
        cv_written.wait(lk, [&] { return written[i] || stop_all; });
      }
      std::lock_guard<std::mutex> lk(m);
      ++exited;
      cv.notify_one();
    });
  bool interrupted = false;
  std::exception_ptr error;
  while (true) {
    std::unique_lock<std::mutex> lk(m);
    cv.wait(lk, [&] { return !queue.empty() || exited == jobs; });
    if (queue.empty()) break;
    Done d = std::move(queue.front());
    queue.pop_front();
    lk.unlock();
    if (d.interrupted) {
      interrupted = true;
    } else if (!error) {
      try {
        write_run(file, *todo[d.index], d.result);
        ++*computed;
        progress.finished(d.result.status == RunStatus::failed);
      } catch (...) {
        error = std::current_exception();
      }
    }
    lk.lock();
    written[d.index] = 1;
    if (error) stop_all = true;
    lk.unlock();
    cv_written.notify_all();
  }
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  return interrupted || next.load() < todo.size();
}

// MPI: tags of the master/worker protocol. A worker sends kResult (empty payload = "ready"), the master answers
// kWork (a serialized RunSpec) or kStop.
constexpr int kResult = 1, kWork = 2, kStop = 3;

// Waits for a message by polling with a growing sleep: a blocking MPI_Recv busy-polls in OpenMPI and would take a
// core away from the workers (rank 0 is mostly idle; -np K on K cores is the intended use).
MPI_Status wait_message(int source, int tag) {
  MPI_Status st;
  int flag = 0;
  auto pause = std::chrono::microseconds(50);
  while (true) {
    MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st);
    if (flag) return st;
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::microseconds(5000));
  }
}

std::string recv_string(const MPI_Status& st) {
  int n = 0;
  MPI_Get_count(&st, MPI_CHAR, &n);
  std::string s(static_cast<std::size_t>(n), '\0');
  MPI_Status st2;
  MPI_Recv(s.data(), n, MPI_CHAR, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, &st2);
  return s;
}

void send_string(const std::string& s, int dest, int tag) {
  MPI_Send(s.data(), static_cast<int>(s.size()), MPI_CHAR, dest, tag, MPI_COMM_WORLD);
}

bool run_master(const Pending& pending, hid_t file, const SweepOptions& opt, Progress& progress, int size,
                std::size_t* computed) {
  std::map<std::string, const RunSpec*> by_id;
  for (const RunSpec* s : pending.todo) by_id[s->run_id] = s;
  std::size_t next = 0;
  int active = size - 1;
  bool interrupted = false;
  std::string write_error;
  while (active > 0) {
    const MPI_Status st = wait_message(MPI_ANY_SOURCE, kResult);
    const std::string payload = recv_string(st);
    if (!payload.empty()) {
      const json j = json::parse(payload);
      bool intr = false;
      const RunResult r = result_from_json(j.at("r"), &intr);
      const RunSpec* spec = by_id.at(j.at("id").get<std::string>());
      if (intr) {
        interrupted = true;
      } else if (write_error.empty()) {
        try {
          write_run(file, *spec, r);
          ++*computed;
          progress.finished(r.status == RunStatus::failed);
        } catch (const std::exception& e) {
          write_error = e.what();  // stop handing out work, let the workers finish, then report
        }
      }
    }
    if (next < pending.todo.size() && !raised(opt.interrupt) && write_error.empty()) {
      send_string(spec_to_json(*pending.todo[next++]).dump(), st.MPI_SOURCE, kWork);
    } else {
      send_string("", st.MPI_SOURCE, kStop);
      --active;
    }
  }
  if (!write_error.empty()) throw std::runtime_error("writing the sweep store: " + write_error);
  return interrupted || next < pending.todo.size();
}

void run_worker(const SweepTask& task, const SweepOptions& opt) {
  send_string("", 0, kResult);
  while (true) {
    const MPI_Status st = wait_message(0, MPI_ANY_TAG);
    const std::string payload = recv_string(st);
    if (st.MPI_TAG == kStop) return;
    const RunSpec spec = spec_from_json(json::parse(payload));
    bool intr = false;
    const RunResult r = run_one(task, spec, opt.interrupt, &intr);
    send_string(json{{"id", spec.run_id}, {"r", result_to_json(r, intr)}}.dump(), 0, kResult);
  }
}

int mpi_size(int* rank) {
  int init = 0, fin = 0;
  MPI_Initialized(&init);
  MPI_Finalized(&fin);
  *rank = 0;
  if (!init || fin) return 1;
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  MPI_Comm_rank(MPI_COMM_WORLD, rank);
  return size;
}

}  // namespace

const char* to_string(RunStatus s) { return s == RunStatus::ok ? "ok" : "failed"; }

std::string run_id_for(const ParameterSet& p, const std::vector<TestCondition>& conditions) {
  std::string text;
  for (const auto& [k, v] : p) text += k + "=" + shortest_number(v) + ";";
  text += "|";
  for (const auto& c : conditions) text += c.label() + "@" + c.group_key() + ";";
  const std::uint64_t h = fnv1a_64(text);
  char b[24];
  std::snprintf(b, sizeof b, "p%016llx", static_cast<unsigned long long>(h));
  return b;
}

void SweepPlan::add(RunSpec spec) {
  if (spec.run_id.empty()) spec.run_id = run_id_for(spec.parameters, spec.conditions);
  if (spec.run_id.find('/') != std::string::npos || spec.run_id == "." || spec.run_id == "..")
    throw std::invalid_argument("run_id '" + spec.run_id + "' must not contain '/'");
  for (const auto& [k, v] : spec.parameters)
    if (k.empty() || kReserved.count(k) || k.find('/') != std::string::npos)
      throw std::invalid_argument("parameter name '" + k + "' is reserved or invalid");
  for (const auto& r : runs_)
    if (r.run_id == spec.run_id) throw std::invalid_argument("duplicate run_id " + spec.run_id + " (same parameter set twice?)");
  runs_.push_back(std::move(spec));
}

SweepPlan SweepPlan::explicit_list(const std::vector<ParameterSet>& sets, const std::vector<TestCondition>& conditions) {
  SweepPlan plan;
  for (const auto& p : sets) plan.add({"", p, conditions});
  return plan;
}

SweepPlan SweepPlan::full_factorial(const std::map<std::string, std::vector<double>>& levels,
                                    const std::vector<TestCondition>& conditions, const ParameterSet& base) {
  std::vector<std::pair<std::string, std::vector<double>>> f(levels.begin(), levels.end());
  for (const auto& [k, v] : f)
    if (v.empty()) throw std::invalid_argument("factor " + k + " has no levels");
  SweepPlan plan;
  std::vector<std::size_t> idx(f.size(), 0);
  while (true) {
    ParameterSet p = base;
    for (std::size_t i = 0; i < f.size(); ++i) p[f[i].first] = f[i].second[idx[i]];
    plan.add({"", p, conditions});
    std::size_t d = f.size();
    while (d > 0 && ++idx[d - 1] == f[d - 1].second.size()) idx[--d] = 0;
    if (d == 0) break;
  }
  return plan;
}

SweepPlan read_sweep_plan(const fs::path& path, const std::vector<TestCondition>& conditions) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string(), 0, "", "cannot open plan file");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  const std::string file = path.string();
  bool ini = false;
  for (const auto& l : lines) {
    const std::string t = trim(l);
    if (t.empty() || t[0] == '#') continue;
    ini = t[0] == '[';
    break;
  }
  SweepPlan plan;
  plan.name = path.stem().string();
  if (ini) {
    std::string section;
    ParameterSet fixed;
    std::map<std::string, std::vector<double>> vary;
    std::map<std::string, long> seen;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const long ln = static_cast<long>(i + 1);
      std::string t = trim(lines[i].substr(0, lines[i].find('#')));
      if (t.empty()) continue;
      if (t.front() == '[') {
        if (t.back() != ']') throw InputError(file, ln, "", "malformed section header");
        section = trim(t.substr(1, t.size() - 2));
        if (section != "sweep" && section != "fixed" && section != "vary")
          throw InputError(file, ln, "", "unknown section [" + section + "] (expected [sweep], [fixed], [vary])");
        continue;
      }
      const auto eq = t.find('=');
      if (eq == std::string::npos) throw InputError(file, ln, "", "expected 'key = value'");
      const std::string key = trim(t.substr(0, eq)), value = trim(t.substr(eq + 1));
      if (section.empty()) throw InputError(file, ln, key, "key outside a section");
      if (section == "sweep") {
        if (key != "name") throw InputError(file, ln, key, "unknown key in [sweep] (only name)");
        plan.name = value;
        continue;
      }
      if (key.find('.') == std::string::npos)
        throw InputError(file, ln, key, "expected a canonical config key 'section.key'");
      if (seen.count(key)) throw InputError(file, ln, key, "given twice (first on line " + std::to_string(seen[key]) + ")");
      seen[key] = ln;
      if (section == "fixed") {
        fixed[key] = parse_double(value, file, ln, key);
      } else {
        std::vector<double> levels;
        for (const auto& tok : split_trimmed(value, ',')) levels.push_back(parse_double(tok, file, ln, key));
        vary[key] = levels;
      }
    }
    if (vary.empty()) throw InputError(file, 0, "", "no [vary] keys: nothing to sweep");
    SweepPlan f = SweepPlan::full_factorial(vary, conditions, fixed);
    f.name = plan.name;
    return f;
  }
  std::vector<std::string> header;
  std::size_t id_col = std::string::npos;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const long ln = static_cast<long>(i + 1);
    const std::string t = trim(lines[i]);
    if (t.empty() || t[0] == '#') continue;
    const auto cells = split_trimmed(t, ',');
    if (header.empty()) {
      header = cells;
      for (std::size_t c = 0; c < header.size(); ++c) {
        if (header[c] == "run_id") {
          id_col = c;
        } else if (header[c].find('.') == std::string::npos) {
          throw InputError(file, ln, header[c], "expected a canonical config key 'section.key' or run_id");
        }
        for (std::size_t d = 0; d < c; ++d)
          if (header[d] == header[c]) throw InputError(file, ln, header[c], "column given twice");
      }
      continue;
    }
    if (cells.size() != header.size())
      throw InputError(file, ln, "", std::to_string(cells.size()) + " cells, header has " + std::to_string(header.size()));
    RunSpec s;
    s.conditions = conditions;
    for (std::size_t c = 0; c < cells.size(); ++c) {
      if (c == id_col)
        s.run_id = cells[c];
      else
        s.parameters[header[c]] = parse_double(cells[c], file, ln, header[c]);
    }
    try {
      plan.add(std::move(s));
    } catch (const std::invalid_argument& e) {
      throw InputError(file, ln, "", e.what());
    }
  }
  if (plan.size() == 0) throw InputError(file, 0, "", "no runs in plan");
  return plan;
}

SweepSummary run_sweep(const SweepPlan& plan, const fs::path& store_path, const SweepTask& task, const SweepOptions& opt) {
  int rank = 0;
  const int size = opt.use_mpi ? mpi_size(&rank) : 1;
  SweepSummary summary;
  summary.n_planned = plan.size();
  if (size > 1 && rank != 0) {
    summary.is_master = false;
    run_worker(task, opt);
    return summary;
  }
  std::size_t computed = 0;
  bool interrupted = false;
  {
    h5::Handle file;
    Pending pending;
    std::string setup_error;
    try {
      file = open_store(store_path, opt.task_description);
      pending = plan_pending(plan, read_runs(file), opt.retry_failed);
    } catch (const std::exception& e) {
      if (size == 1) throw;
      setup_error = e.what();  // workers still wait for work: release them before reporting
    }
    Progress progress(opt.progress, plan.size(), pending.done_before, pending.failed_before, pending.todo.size());
    if (opt.progress && pending.failed_before > 0 && !opt.retry_failed)
      std::fprintf(stderr, "sweep: %zu run(s) failed earlier and are kept as failed (--retry-failed reruns them)\n",
                   pending.failed_before);
    if (size > 1)
      interrupted = run_master(pending, file, opt, progress, size, &computed);
    else
      interrupted = run_local(pending, file, task, opt, progress, &computed);
    progress.close();
    if (!setup_error.empty()) throw std::runtime_error(setup_error);
    summary.n_skipped = pending.done_before;
  }
  summary.n_computed = computed;
  summary.interrupted = interrupted;
  const auto all = read_sweep_store(store_path);
  for (const auto& spec : plan.runs()) {
    const auto it = all.find(spec.run_id);
    if (it == all.end()) continue;
    if (it->second.status == RunStatus::failed) ++summary.n_failed;
    summary.results[spec.run_id] = it->second;
  }
  return summary;
}

std::map<std::string, RunResult> read_sweep_store(const fs::path& store_path, std::map<std::string, ParameterSet>* specs) {
  h5::Handle f = h5::open_file(store_path, false);
  std::map<std::string, RunResult> out;
  for (auto& [id, s] : read_runs(f)) {
    if (specs) (*specs)[id] = s.parameters;
    out[id] = std::move(s.result);
  }
  return out;
}

void write_sweep_csv(const SweepPlan& plan, const SweepSummary& summary, const fs::path& csv_path) {
  std::set<std::string> keys, outputs;
  std::map<std::string, const RunSpec*> specs;
  for (const auto& s : plan.runs()) {
    specs[s.run_id] = &s;
    for (const auto& [k, v] : s.parameters) keys.insert(k);
  }
  for (const auto& [id, r] : summary.results)
    for (const auto& [k, v] : r.outputs) outputs.insert(k);
  if (csv_path.has_parent_path()) fs::create_directories(csv_path.parent_path());
  const fs::path tmp = csv_path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    out << "run_id,status";
    for (const auto& k : keys) out << "," << k;
    for (const auto& k : outputs) out << "," << k;
    out << ",error\n";
    for (const auto& [id, spec] : specs) {
      const auto it = summary.results.find(id);
      out << id << "," << (it == summary.results.end() ? "pending" : to_string(it->second.status));
      for (const auto& k : keys) {
        const auto p = spec->parameters.find(k);
        out << "," << (p == spec->parameters.end() ? "" : shortest_number(p->second));
      }
      for (const auto& k : outputs) {
        out << ",";
        if (it == summary.results.end()) continue;
        const auto o = it->second.outputs.find(k);
        if (o != it->second.outputs.end()) out << shortest_number(o->second);
      }
      std::string err = it == summary.results.end() ? "" : it->second.error;
      for (char& c : err)
        if (c == '\n' || c == '\r') c = ' ';
      std::string quoted = "\"";
      for (char c : err) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
      out << "," << (err.empty() ? "" : quoted + "\"") << "\n";
    }
  }
  fs::rename(tmp, csv_path);
}

// --- evaluators -------------------------------------------------------------------------------------------

SweepTask evaluator_task(EvaluatorFactory factory) {
  return [factory = std::move(factory)](const RunSpec& spec) {
    std::set<std::string> labels;
    for (const auto& c : spec.conditions)
      if (!labels.insert(c.label()).second) throw std::invalid_argument("two conditions share the label " + c.label());
    const std::unique_ptr<ModelEvaluator> ev = factory();
    const Evaluation e = ev->evaluate_full(spec.parameters, spec.conditions);
    RunResult r;
    for (std::size_t i = 0; i < spec.conditions.size(); ++i) {
      const std::string label = spec.conditions[i].label();
      r.outputs["tau_sh_Pa:" + label] = e.tau_sh_Pa[i];
      if (e.tau_pre_Pa.size() == spec.conditions.size()) r.outputs["tau_pre_Pa:" + label] = e.tau_pre_Pa[i];
    }
    return r;
  };
}

SweepEvaluator::SweepEvaluator(EvaluatorFactory factory, fs::path store_path, SweepOptions options)
    : factory_(std::move(factory)), prototype_(factory_()), store_path_(std::move(store_path)), options_(std::move(options)) {
  if (options_.task_description.empty()) options_.task_description = prototype_->description();
  // Callers (calibration loops) run on every rank alike and need the results, so the batch runs in-process.
  options_.use_mpi = false;
}

std::string SweepEvaluator::description() const { return prototype_->description(); }
ParameterSet SweepEvaluator::defaults() const { return prototype_->defaults(); }

std::optional<Evaluation> SweepEvaluator::cached(const ParameterSet& full, const std::vector<TestCondition>& conditions) const {
  const auto it = cache_.find(run_id_for(full, conditions));
  if (it == cache_.end()) return std::nullopt;
  if (it->second.status != RunStatus::ok)
    throw std::runtime_error("sweep run " + it->first + " failed: " + it->second.error);
  Evaluation e;
  for (const auto& c : conditions) {
    const auto sh = it->second.outputs.find("tau_sh_Pa:" + c.label());
    if (sh == it->second.outputs.end()) throw std::runtime_error("sweep run " + it->first + " lacks tau_sh for " + c.label());
    e.tau_sh_Pa.push_back(sh->second);
    const auto pre = it->second.outputs.find("tau_pre_Pa:" + c.label());
    if (pre != it->second.outputs.end()) e.tau_pre_Pa.push_back(pre->second);
  }
  if (e.tau_pre_Pa.size() != conditions.size()) e.tau_pre_Pa.clear();
  return e;
}

std::vector<Evaluation> SweepEvaluator::evaluate_batch(const std::vector<ParameterSet>& sets,
                                                       const std::vector<TestCondition>& conditions) {
  // Full parameter sets (defaults + overrides) identify a run, so evaluate({mu}) and evaluate({mu, gamma0}) with
  // gamma0 the default share one stored run.
  const ParameterSet base = defaults();
  SweepPlan plan;
  std::set<std::string> planned;
  for (const auto& p : sets) {
    ParameterSet full = base;
    for (const auto& [k, v] : p) full[k] = v;
    const std::string id = run_id_for(full, conditions);
    if (cache_.count(id) || !planned.insert(id).second) continue;
    plan.add({id, full, conditions});
  }
  if (plan.size() > 0) {
    const SweepSummary s = run_sweep(plan, store_path_, evaluator_task(factory_), options_);
    if (s.interrupted) throw std::runtime_error("sweep interrupted; rerun to resume from " + store_path_.string());
    for (const auto& [id, r] : s.results) cache_[id] = r;
  }
  std::vector<Evaluation> out;
  for (const auto& p : sets) out.push_back(evaluate_full(p, conditions));  // counts runs; served from the cache
  return out;
}

Evaluation SweepEvaluator::do_evaluate(const ParameterSet& full, const std::vector<TestCondition>& conditions) {
  if (auto e = cached(full, conditions)) return *e;
  const std::string id = run_id_for(full, conditions);
  SweepPlan plan;
  plan.add({id, full, conditions});
  SweepOptions one = options_;
  one.progress = false;
  const SweepSummary s = run_sweep(plan, store_path_, evaluator_task(factory_), one);
  for (const auto& [rid, r] : s.results) cache_[rid] = r;
  if (auto e = cached(full, conditions)) return *e;
  throw std::runtime_error("sweep run " + id + " did not finish");
}

}  // namespace rstdem::pipeline
