// `demcal campaigns run --executor mpi` under mpirun with 3 ranks on this machine (rank 0 and two
// worker ranks, oversubscribed on a small CI machine): the same stored results as the local
// executor, a rerun that computes nothing, a worker rank killed with SIGKILL and the rerun that
// recomputes only the runs that were in flight, and bad input reported once with exit status 2.
#include <catch2/catch.hpp>

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include "demcal/db/hash.hpp"
#include "demcal/db/store.hpp"
#include "process.hpp"

using demcal::testing::counts;
using demcal::testing::lines_of;
using demcal::testing::Process;
using demcal::testing::read_text;
using demcal::testing::run_demcal;
using demcal::testing::seed_campaign;
using demcal::testing::TempDir;
using demcal::testing::write_text;
namespace db = demcal::db;
using json = nlohmann::json;

namespace {

constexpr int kRanks = 3;

std::vector<std::string> mpirun_args(const std::vector<std::string>& demcal_args) {
  // --mca btl_vader_single_copy_mechanism none: containers forbid the cross-memory attach that
  // Open MPI's shared-memory transport tries first, and it warns on every run otherwise.
  std::vector<std::string> a = {DEMCAL_MPIEXEC,
                                "--oversubscribe",
                                "--allow-run-as-root",
                                "--mca",
                                "btl_vader_single_copy_mechanism",
                                "none",
                                "-np",
                                std::to_string(kRanks),
                                DEMCAL_EXE};
  a.insert(a.end(), demcal_args.begin(), demcal_args.end());
  return a;
}

pid_t spawn(const std::vector<std::string>& args, const std::string& out_file,
            const std::string& err_file) {
  return demcal::testing::spawn_program(args, out_file, err_file);
}

Process run_mpi(const std::vector<std::string>& demcal_args, TempDir& dir) {
  static int n = 0;
  const std::string id = std::to_string(n++);
  const std::string out = dir.file("mpi-out" + id), err = dir.file("mpi-err" + id);
  Process p;
  p.rc = demcal::testing::wait_status(spawn(mpirun_args(demcal_args), out, err));
  p.out = read_text(out);
  p.err = read_text(err);
  return p;
}

std::vector<std::string> run_args(const std::string& cfg, const std::string& store,
                                  const std::vector<std::string>& more = {}) {
  std::vector<std::string> a = {"campaigns", "run", "--config", cfg, "--db", store};
  a.insert(a.end(), more.begin(), more.end());
  return a;
}

std::string last_line(const std::string& out) {
  const auto lines = lines_of(out);
  return lines.empty() ? std::string() : lines.back();
}

/// Every stored result of the two stores is the same: runs (ids, configurations, statuses,
/// reasons, responses bit for bit), surrogates (coefficients, diagnostics) and calibrations
/// (optima, intervals, predictions, verified values and errors).
void check_same_results(const std::string& a_path, const std::string& b_path) {
  const db::Store a(a_path, db::OpenMode::read_only), b(b_path, db::OpenMode::read_only);
  const auto ra = a.runs({}), rb = b.runs({});
  REQUIRE(ra.size() == rb.size());
  for (std::size_t i = 0; i < ra.size(); ++i) {
    INFO("run " << ra[i].id.value);
    CHECK(ra[i].id.value == rb[i].id.value);
    CHECK(ra[i].config_hash == rb[i].config_hash);
    CHECK(ra[i].status == rb[i].status);
    CHECK(ra[i].reason == rb[i].reason);
    REQUIRE(ra[i].responses.size() == rb[i].responses.size());
    for (std::size_t k = 0; k < ra[i].responses.size(); ++k) {
      CHECK(ra[i].responses[k].name == rb[i].responses[k].name);
      CHECK(ra[i].responses[k].value == rb[i].responses[k].value); // bit for bit
      CHECK(ra[i].responses[k].curve == rb[i].responses[k].curve);
    }
  }
  const auto ca = a.campaigns(), cb = b.campaigns();
  REQUIRE(ca.size() == cb.size());
  for (std::size_t c = 0; c < ca.size(); ++c) {
    CHECK(ca[c].config_hash == cb[c].config_hash);
    CHECK(ca[c].status == cb[c].status);
    const auto sa = a.surrogates(ca[c].id), sb = b.surrogates(cb[c].id);
    REQUIRE(sa.size() == sb.size());
    for (std::size_t i = 0; i < sa.size(); ++i) {
      CHECK(sa[i].coefficients == sb[i].coefficients);
      CHECK(sa[i].diagnostics == sb[i].diagnostics);
    }
    const auto ka = a.calibrations(ca[c].id), kb = b.calibrations(cb[c].id);
    REQUIRE(ka.size() == kb.size());
    for (std::size_t i = 0; i < ka.size(); ++i) {
      CHECK(ka[i].optimum == kb[i].optimum);
      CHECK(ka[i].intervals == kb[i].intervals);
      CHECK(ka[i].predicted == kb[i].predicted);
      CHECK(ka[i].verified == kb[i].verified);
      CHECK(ka[i].error == kb[i].error);
      CHECK(ka[i].status == kb[i].status);
    }
  }
}

/// The pid of the process started by mpirun `launcher` as MPI rank `rank`, or -1.
pid_t rank_pid(pid_t launcher, int rank) {
  DIR* d = ::opendir("/proc");
  if (!d) return -1;
  pid_t found = -1;
  while (dirent* e = ::readdir(d)) {
    const pid_t pid = static_cast<pid_t>(std::atol(e->d_name));
    if (pid <= 0) continue;
    std::ifstream stat("/proc/" + std::string(e->d_name) + "/stat");
    std::string line;
    std::getline(stat, line);
    // pid (comm) state ppid ...: comm may hold spaces, so read after the last ')'.
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 1));
    std::string state;
    long ppid = 0;
    rest >> state >> ppid;
    if (ppid != launcher) continue;
    std::ifstream env("/proc/" + std::string(e->d_name) + "/environ", std::ios::binary);
    std::string var;
    while (std::getline(env, var, '\0'))
      if (var == "OMPI_COMM_WORLD_RANK=" + std::to_string(rank)) found = pid;
    if (found > 0) break;
  }
  ::closedir(d);
  return found;
}

std::string trace_key(const db::RunRecord& r) {
  return db::canonical_hash({{"parameters", r.parameters}, {"seed", r.seed}}).substr(0, 16);
}

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1))
    ++n;
  return n;
}

} // namespace

TEST_CASE("An MPI campaign stores exactly the local executor's results",
          "[cluster][mpi][integration]") {
  TempDir dir;
  const std::string cfg = dir.file("c.json");
  write_text(cfg, seed_campaign(2.0, 2).dump(2));
  const std::string local = dir.file("local.sqlite"), mpi = dir.file("mpi.sqlite");

  const auto l = run_demcal(
      {"campaigns", "run", "--config", cfg, "--db", local, "--jobs", "2", "--executor", "local"});
  INFO(l.out << l.err);
  REQUIRE(l.rc == 0);
  CHECK_THAT(l.err, Catch::Contains("executor: local, 2 runs at a time x 1 thread each"));

  const auto m = run_mpi(run_args(cfg, mpi, {"--executor", "mpi"}), dir);
  INFO(m.out << m.err);
  REQUIRE(m.rc == 0);
  // Rank 0 alone prints: one report, and the executor line names the two worker ranks.
  CHECK(occurrences(m.out, "verified error:") == 1);
  CHECK_THAT(m.err, Catch::Contains("executor: mpi, 2 worker ranks on 1 host"));
  CHECK(last_line(m.out) == last_line(l.out));
  check_same_results(local, mpi);

  // A rerun under MPI computes nothing and adds no row.
  const auto before = counts(mpi);
  const auto again = run_mpi(run_args(cfg, mpi, {"--executor", "mpi", "--json"}), dir);
  INFO(again.out << again.err);
  REQUIRE(again.rc == 0);
  const json j = json::parse(again.out);
  CHECK(j.at("computed") == 0);
  CHECK(j.at("executor") == "mpi");
  CHECK(counts(mpi) == before);
}

TEST_CASE("A worker rank killed mid-campaign: the rerun recomputes only the lost runs",
          "[cluster][mpi][integration][resume]") {
  TempDir dir;
  const std::string store = dir.file("s.sqlite"), trace = dir.file("trace.txt");
  const std::string cfg = dir.file("slow.json"), reference_cfg = dir.file("fast.json");
  json slow = seed_campaign(2.0, 2);
  write_text(reference_cfg, slow.dump());
  slow["simulator"]["sleep_s"] = 0.25;
  slow["simulator"]["trace_file"] = trace;
  write_text(cfg, slow.dump());

  const pid_t launcher = spawn(mpirun_args(run_args(cfg, store, {"--executor", "mpi"})),
                               dir.file("o1"), dir.file("e1"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (;;) {
    REQUIRE(std::chrono::steady_clock::now() < deadline);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    try {
      const db::Store s(store, db::OpenMode::read_only);
      if (s.runs({.status = db::RunStatus::done}, false).size() >= 4) break;
    } catch (const std::exception&) {
      // Rank 0 has not created the store yet; the deadline turns "never" into a failure.
    }
  }
  const pid_t worker = rank_pid(launcher, 1);
  REQUIRE(worker > 0);
  REQUIRE(::kill(worker, SIGKILL) == 0);
  // Open MPI ends the whole job when a rank dies.
  const int launcher_rc = demcal::testing::wait_status(launcher);
  INFO(read_text(dir.file("o1")) << read_text(dir.file("e1")));
  CHECK(launcher_rc != 0);

  std::map<std::int64_t, db::RunRecord> done_at_kill;
  std::size_t lost = 0;
  {
    const db::Store s(store, db::OpenMode::read_only);
    for (const auto& r : s.runs({}, false)) {
      if (r.status == db::RunStatus::done) done_at_kill.emplace(r.id.value, r);
      lost += r.status == db::RunStatus::running;
    }
  }
  // Two worker ranks of two slots each keep four runs in flight most of the time.
  if (lost == 0) WARN("no run was in flight when the rank died");
  const std::size_t lines_at_kill = lines_of(read_text(trace)).size();

  // The same command again.
  const auto resumed = run_mpi(run_args(cfg, store, {"--executor", "mpi"}), dir);
  INFO(resumed.out << resumed.err);
  REQUIRE(resumed.rc == 0);
  if (lost > 0)
    CHECK_THAT(resumed.out,
               Catch::Contains(std::to_string(lost) + " interrupted runs re-run in place"));

  // The uninterrupted campaign, run locally, in its own store.
  const std::string reference = dir.file("reference.sqlite");
  const auto ref = run_demcal(run_args(reference_cfg, reference));
  REQUIRE(ref.rc == 0);
  CHECK(last_line(resumed.out) == last_line(ref.out));
  check_same_results(reference, store);

  // Only the runs not done at the kill were computed again, each once; a done run was not
  // touched.
  const db::Store s(store, db::OpenMode::read_only);
  const auto runs = s.runs({});
  std::map<std::string, int> traced;
  for (const std::string& l : lines_of(read_text(trace)))
    ++traced[l];
  for (const auto& x : runs) {
    const auto it = done_at_kill.find(x.id.value);
    if (it == done_at_kill.end()) continue;
    CHECK(x.attempts == 1);
    CHECK(x.ended_at == it->second.ended_at);
    CHECK(traced.at(trace_key(x)) == 1);
  }
  CHECK(lines_of(read_text(trace)).size() - lines_at_kill == runs.size() - done_at_kill.size());
}

TEST_CASE("Bad input under mpirun is reported once by rank 0 with exit status 2",
          "[cluster][mpi][integration]") {
  TempDir dir;
  const std::string cfg = dir.file("bad.json"), store = dir.file("s.sqlite");
  json bad = seed_campaign(2.0, 2);
  bad["tolerence"] = 3;
  write_text(cfg, bad.dump());
  const auto p = run_mpi(run_args(cfg, store, {"--executor", "mpi"}), dir);
  INFO(p.out << p.err);
  CHECK(p.rc == 2);
  CHECK(occurrences(p.err, "unknown key \"tolerence\"") == 1);
  CHECK_FALSE(std::filesystem::exists(store));
}

TEST_CASE("The MPI executor refuses a job of one rank", "[cluster][mpi][integration]") {
  TempDir dir;
  const std::string cfg = dir.file("c.json"), store = dir.file("s.sqlite");
  write_text(cfg, seed_campaign(2.0, 2).dump());
  std::vector<std::string> args = mpirun_args(run_args(cfg, store));
  args[7] = "1"; // -np 1
  args.push_back("--executor");
  args.push_back("mpi");
  const pid_t pid = spawn(args, dir.file("o"), dir.file("e"));
  const int rc = demcal::testing::wait_status(pid);
  const std::string err = read_text(dir.file("e"));
  INFO(err);
  CHECK(rc == 2);
  CHECK_THAT(err, Catch::Contains("needs at least 2 MPI ranks"));
  CHECK_FALSE(std::filesystem::exists(store));
}

TEST_CASE("synth and diagnose under mpirun give exactly the local executor's dataset and store",
          "[cluster][mpi][integration]") {
  // A truth with an effect, two powders, FT4 beds and a mixer, at the micro preset: every kind of
  // simulation these commands describe to the worker ranks (ft4 and mixer, parameter sets inline).
  TempDir dir;
  const std::string truth = dir.file("truth.json");
  write_text(truth, R"({
    "format": "demcal-truth", "schema_version": 1, "name": "mpi_micro", "fidelity": "micro",
    "seed": 5, "effects": {"rate_dependence": {"exponent": 0.6}},
    "powders": {"P_5": {}, "W_6": {"parameters": {"mu_pp": 0.45}}},
    "ft4": {"tip_speeds_mm_s": [100], "repeats": 2, "stroke_mm": 15},
    "mixing": [{"experiment": "dry_P_5_W_6", "stops_s": [0, 0.5]}]
  })");
  const auto l = run_demcal({"synth", "--truth", truth, "--out", dir.file("local.json"), "--jobs",
                             "2", "--executor", "local"});
  INFO(l.out << l.err);
  REQUIRE(l.rc == 0);
  CHECK_THAT(l.err, Catch::Contains("executor: local, 2 simulations at a time"));
  // Under MPI with a store: rank 0 commits each simulation, and the same command again serves
  // them all and writes the same dataset.
  const std::vector<std::string> mpi_synth = {
      "synth", "--truth",    truth, "--out", dir.file("mpi.json"),    "--jobs",
      "1",     "--executor", "mpi", "--db",  dir.file("synth.sqlite")};
  const auto m = run_mpi(mpi_synth, dir);
  INFO(m.out << m.err);
  REQUIRE(m.rc == 0);
  CHECK_THAT(m.err, Catch::Contains("executor: mpi, 2 worker ranks on 1 host"));
  CHECK(occurrences(m.out, "dataset: 2 material and 1 mixing documents") == 1);
  CHECK_THAT(m.out, Catch::Contains("0 of 3 simulations served from it"));
  CHECK(read_text(dir.file("mpi.json")) == read_text(dir.file("local.json")));
  const auto again = run_mpi(mpi_synth, dir);
  INFO(again.out << again.err);
  REQUIRE(again.rc == 0);
  CHECK_THAT(again.out, Catch::Contains("3 of 3 simulations served from it"));
  CHECK(read_text(dir.file("mpi.json")) == read_text(dir.file("local.json")));

  // The calibrated sets are the materials' own (P_5's defaults; W_6's, whatever the truth's
  // mu_pp): the parameter objects of the bundled material files.
  std::vector<std::string> params;
  for (const char* name : {"P_5", "W_6"}) {
    const json material = json::parse(read_text(std::string(DEMCAL_SOURCE_DIR) +
                                                "/experiments/data/materials/" + name + ".json"));
    const std::string file = dir.file(std::string(name) + ".params.json");
    write_text(file, material.at("dem_parameters").dump());
    params.push_back(std::string(name) + "=" + file);
  }
  auto diagnose = [&](const std::string& tag, std::vector<std::string> more) {
    std::vector<std::string> a = {"diagnose",
                                  "--data",
                                  dir.file("local.json"),
                                  "--parameters",
                                  params[0] + "," + params[1],
                                  "--fidelity",
                                  "micro",
                                  "--stroke",
                                  "15",
                                  "--replicas",
                                  "1",
                                  "--candidates",
                                  "none",
                                  "--db",
                                  dir.file(tag + ".sqlite"),
                                  "--out",
                                  dir.file(tag)};
    a.insert(a.end(), more.begin(), more.end());
    return a;
  };
  const auto dl = run_demcal(diagnose("dlocal", {"--jobs", "2"}));
  INFO(dl.out << dl.err);
  REQUIRE(dl.rc == 0);
  const auto dm = run_mpi(diagnose("dmpi", {"--executor", "mpi", "--jobs", "1"}), dir);
  INFO(dm.out << dm.err);
  REQUIRE(dm.rc == 0);
  CHECK_THAT(dm.err, Catch::Contains("demcal diagnose: executor: mpi, 2 worker ranks on 1 host"));
  check_same_results(dir.file("dlocal.sqlite"), dir.file("dmpi.sqlite"));
  const json a = json::parse(read_text(dir.file("dlocal/diagnosis.json")));
  const json b = json::parse(read_text(dir.file("dmpi/diagnosis.json")));
  CHECK(a.at("groups") == b.at("groups"));
  CHECK(a.at("runs").size() == 3); // two FT4 conditions and the mixer, one seed each
  CHECK(a.at("runs") == b.at("runs"));
}
