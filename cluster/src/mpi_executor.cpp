#include "demcal/cluster/mpi_executor.hpp"

#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <exception>
#include <thread>
#include <utility>

#include "demcal/db/hash.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/json_input.hpp"
#include "wire.hpp"

namespace demcal::cluster {

namespace {

// Message tags. A hello goes from each worker to rank 0 once; simulator definitions, tasks and the
// stop message from rank 0 to a worker; results from a worker to rank 0.
constexpr int kHello = 1, kTask = 2, kResult = 3, kStop = 4, kDefine = 5;

// What travels in place of a result when Simulator::run threw.
enum class ErrorKind : std::uint8_t { none = 0, input = 1, invariant = 2, other = 3 };

void check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int n = 0;
  MPI_Error_string(rc, text, &n);
  throw InvariantError(std::string("MPI: ") + what + " failed: " + std::string(text, n));
}

// Waiting by polling with a growing pause, not in a blocking MPI_Recv: Open MPI's blocking calls
// spin a core at 100 %, which would take a core from the simulations (rank 0 waits for whole DEM
// runs; on one node it shares the cores with them). Runs last seconds, so a 20 ms latency is
// nothing.
class Backoff {
public:
  void reset() { pause_ = std::chrono::microseconds(50); }
  void pause() {
    std::this_thread::sleep_for(pause_);
    pause_ = std::min<std::chrono::microseconds>(pause_ * 2, std::chrono::milliseconds(20));
  }

private:
  std::chrono::microseconds pause_{50};
};

// Whether a message from `source` with `tag` is waiting; its status in *st.
bool probe(int source, int tag, MPI_Status* st) {
  int flag = 0;
  check(MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, st), "MPI_Iprobe");
  return flag != 0;
}

MPI_Status wait_for(int source, int tag) {
  MPI_Status st;
  Backoff b;
  while (!probe(source, tag, &st))
    b.pause();
  return st;
}

std::vector<unsigned char> receive(const MPI_Status& st) {
  int n = 0;
  check(MPI_Get_count(&st, MPI_BYTE, &n), "MPI_Get_count");
  std::vector<unsigned char> bytes(static_cast<std::size_t>(n));
  check(MPI_Recv(bytes.data(), n, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE),
        "MPI_Recv");
  return bytes;
}

void send(const wire::Writer& w, int dest, int tag) {
  const auto& b = w.bytes();
  check(MPI_Send(b.data(), static_cast<int>(b.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD),
        "MPI_Send");
}

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof(name) - 1) != 0) return "unknown host";
  return name;
}

std::string rank_label(int rank, const std::string& host) {
  return "rank " + std::to_string(rank) + " on " + host;
}

// ---- results on the wire ------------------------------------------------------------------------

void put_completion(wire::Writer& w, const calibration::RunCompletion& c) {
  w.put(static_cast<std::uint64_t>(c.task));
  if (c.error) {
    ErrorKind kind = ErrorKind::other;
    std::string what;
    try {
      std::rethrow_exception(c.error);
    } catch (const InputError& e) {
      kind = ErrorKind::input;
      what = e.what();
    } catch (const InvariantError& e) {
      kind = ErrorKind::invariant;
      what = e.what();
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
      what = "an exception that is not a std::exception";
    }
    w.put(static_cast<std::uint8_t>(kind));
    w.put(what);
    return;
  }
  w.put(static_cast<std::uint8_t>(ErrorKind::none));
  const calibration::SimulationResult& r = c.result;
  w.put(static_cast<std::uint8_t>(r.status == calibration::SimulationResult::Status::done));
  w.put(r.reason);
  w.put(r.wall_time_s);
  w.put(static_cast<std::uint64_t>(r.scalars.size()));
  for (const auto& [name, v] : r.scalars) {
    w.put(name);
    w.put(v);
  }
  w.put(static_cast<std::uint64_t>(r.curves.size()));
  for (const auto& [name, curve] : r.curves) {
    w.put(name);
    w.put(static_cast<std::uint64_t>(curve.size()));
    for (const auto& [x, y] : curve) {
      w.put(x);
      w.put(y);
    }
  }
}

calibration::RunCompletion get_completion(wire::Reader& r, const std::string& from) {
  calibration::RunCompletion c;
  c.task = static_cast<std::size_t>(r.get<std::uint64_t>());
  const auto kind = static_cast<ErrorKind>(r.get<std::uint8_t>());
  if (kind != ErrorKind::none) {
    // The exception is rebuilt with its kind, so that rank 0 exits as a local campaign would
    // (2 for an InputError, 3 otherwise).
    const std::string what = r.get_string();
    if (kind == ErrorKind::input)
      c.error = std::make_exception_ptr(InputError(what));
    else if (kind == ErrorKind::invariant)
      c.error = std::make_exception_ptr(InvariantError(what));
    else
      c.error = std::make_exception_ptr(std::runtime_error(what + " (on " + from + ")"));
    r.finish();
    return c;
  }
  calibration::SimulationResult& res = c.result;
  res.status = r.get<std::uint8_t>() != 0 ? calibration::SimulationResult::Status::done
                                          : calibration::SimulationResult::Status::failed;
  res.reason = r.get_string();
  res.wall_time_s = r.get<double>();
  for (auto n = r.get<std::uint64_t>(); n > 0; --n) {
    std::string name = r.get_string();
    res.scalars[std::move(name)] = r.get<double>();
  }
  for (auto n = r.get<std::uint64_t>(); n > 0; --n) {
    std::string name = r.get_string();
    calibration::Curve curve;
    for (auto m = r.get<std::uint64_t>(); m > 0; --m) {
      const double x = r.get<double>();
      curve.emplace_back(x, r.get<double>());
    }
    res.curves[std::move(name)] = std::move(curve);
  }
  r.finish();
  return c;
}

} // namespace

std::string simulator_identity(const calibration::Simulator& simulator) {
  return db::canonical_hash({{"experiment_kind", simulator.kind()},
                             {"fidelity", simulator.fidelity()},
                             {"material", simulator.material()},
                             {"experiment", simulator.configuration()}});
}

// ---- MpiSession ---------------------------------------------------------------------------------

MpiSession::MpiSession() : host_(host_name()) {
  int initialised = 0;
  check(MPI_Initialized(&initialised), "MPI_Initialized");
  DEMCAL_ASSERT(!initialised, "one MpiSession per process");
  int provided = 0;
  check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  // Errors come back as return codes, which check() turns into exceptions in this code: no error
  // handler (a C callback) ever runs C++ that could throw.
  check(MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN), "MPI_Comm_set_errhandler");
  check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
  check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
}

MpiSession::~MpiSession() {
  if (primary()) {
    release_workers();
  } else if (!finished_) {
    // Rank 0 may be waiting for this rank's hello or results: end the job rather than hang it.
    MPI_Abort(MPI_COMM_WORLD, 3);
  }
  MPI_Finalize();
}

void MpiSession::release_workers() noexcept {
  if (!primary() || released_) return;
  released_ = true;
  try {
    for (int r = 1; r < size_; ++r) {
      receive(wait_for(r, kHello));
      send(wire::Writer(), r, kStop);
    }
  } catch (...) {
    // Nothing better to do in a destructor than to end the job.
    MPI_Abort(MPI_COMM_WORLD, 3);
  }
}

// ---- MpiPool and MpiExecutor (rank 0)
// ------------------------------------------------------------

MpiPool::MpiPool(MpiSession& session, const std::string& own_identity) : session_(session) {
  DEMCAL_ASSERT(session.primary(), "the MPI executor runs on rank 0");
  if (session.size() < 2)
    throw InputError("--executor mpi needs at least 2 MPI ranks (rank 0 owns the store, the others "
                     "run simulations); this job has 1: start it with mpirun -np K or srun");
  std::string problem;
  bool input = true;
  for (int r = 1; r < session.size(); ++r) {
    const std::vector<unsigned char> bytes = receive(wait_for(r, kHello));
    wire::Reader in(bytes);
    WorkerInfo w;
    w.rank = r;
    w.host = in.get_string();
    if (in.get<std::uint8_t>() == 0) {
      const bool worker_input = in.get<std::uint8_t>() != 0;
      const std::string what = in.get_string();
      in.finish();
      if (problem.empty()) {
        problem = rank_label(r, w.host) + ": " + what;
        input = worker_input;
      }
      workers_.push_back(w);
      continue;
    }
    const std::string theirs = in.get_string();
    w.slots = in.get<std::int32_t>();
    w.threads_per_run = in.get<std::int32_t>();
    w.cores = in.get<std::uint32_t>();
    in.finish();
    if (theirs != own_identity && problem.empty())
      problem =
          own_identity.empty() || theirs.empty()
              ? rank_label(r, w.host) + " runs another demcal command than rank 0"
              : rank_label(r, w.host) + " built another simulator than rank 0 (identity " +
                    theirs.substr(0, 12) + " against " + own_identity.substr(0, 12) +
                    "): every rank must read the same input files and the same demcal version";
    workers_.push_back(w);
  }
  if (!problem.empty()) {
    // Every hello is in: the stop message lets each worker end cleanly before the error is
    // reported.
    for (int r = 1; r < session.size(); ++r)
      send(wire::Writer(), r, kStop);
    session.mark_released();
    if (input) throw InputError(problem);
    throw std::runtime_error(problem);
  }
  in_flight_.assign(workers_.size(), 0);
  told_.assign(workers_.size(), {});
  for (const WorkerInfo& w : workers_)
    slots_ += w.slots;
}

MpiPool::~MpiPool() {
  try {
    for (const WorkerInfo& w : workers_)
      send(wire::Writer(), w.rank, kStop);
    // The runs in flight finish on their ranks (a simulation cannot be cancelled); their results
    // are received so that no worker blocks on a send to a rank that stopped listening.
    while (busy())
      (void)wait();
  } catch (...) {
    MPI_Abort(MPI_COMM_WORLD, 3);
  }
  session_.mark_released();
}

std::string MpiPool::describe() const {
  std::vector<std::string> hosts;
  for (const WorkerInfo& w : workers_)
    if (std::find(hosts.begin(), hosts.end(), w.host) == hosts.end()) hosts.push_back(w.host);
  std::string s = std::to_string(workers_.size()) + " worker rank" +
                  (workers_.size() == 1 ? "" : "s") + " on " + std::to_string(hosts.size()) +
                  " host" + (hosts.size() == 1 ? "" : "s") + ", " + std::to_string(slots_) +
                  " runs at a time (";
  for (std::size_t i = 0; i < workers_.size(); ++i) {
    const WorkerInfo& w = workers_[i];
    if (i > 0) s += "; ";
    s += rank_label(w.rank, w.host) + ": " + std::to_string(w.slots) + " x " +
         std::to_string(w.threads_per_run) + " thread" + (w.threads_per_run == 1 ? "" : "s") +
         " of " + std::to_string(w.cores) + " cores";
  }
  return s + ")";
}

std::uint32_t MpiPool::index_of(const calibration::SimulatorSource& simulator) {
  DEMCAL_ASSERT(simulator.simulator != nullptr, "a simulator source without its simulator");
  DEMCAL_ASSERT(simulator.source.is_object(), "a simulator source that is not a JSON object");
  const std::string identity = simulator_identity(*simulator.simulator);
  const auto [it, added] =
      index_.emplace(identity, static_cast<std::uint32_t>(identities_.size() + 1));
  if (added) {
    identities_.push_back(identity);
    sources_.push_back(simulator.source.dump());
  }
  return it->second;
}

void MpiPool::submit(std::uint32_t simulator, const calibration::RunTask& task) {
  // The worker with the most free slots (the lowest rank among equals): where a run goes never
  // changes its result, only how evenly the ranks are loaded.
  std::size_t best = workers_.size();
  int best_free = 0;
  for (std::size_t i = 0; i < workers_.size(); ++i) {
    const int free = workers_[i].slots - in_flight_[i];
    if (free > best_free) {
      best = i;
      best_free = free;
    }
  }
  DEMCAL_ASSERT(best < workers_.size(), "a run submitted with every worker slot busy");
  DEMCAL_ASSERT(task_worker_.count(task.task) == 0, "a task submitted twice");
  DEMCAL_ASSERT(simulator <= identities_.size(), "a run of a simulator the pool does not know");
  const int rank = workers_[best].rank;
  if (simulator > 0) {
    std::vector<bool>& told = told_[best];
    if (told.size() < simulator) told.resize(simulator, false);
    if (!told[simulator - 1]) {
      wire::Writer d;
      d.put(simulator);
      d.put(identities_[simulator - 1]);
      d.put(sources_[simulator - 1]);
      send(d, rank, kDefine);
      told[simulator - 1] = true;
    }
  }
  wire::Writer w;
  w.put(simulator);
  w.put(static_cast<std::uint64_t>(task.task));
  w.put(task.seed);
  w.put(static_cast<std::uint64_t>(task.parameters.size()));
  for (const auto& [name, v] : task.parameters) {
    w.put(name);
    w.put(v);
  }
  send(w, rank, kTask);
  ++in_flight_[best];
  task_worker_[task.task] = rank;
}

calibration::RunCompletion MpiPool::wait() {
  DEMCAL_ASSERT(busy(), "waiting for a run with none in flight");
  const MPI_Status st = wait_for(MPI_ANY_SOURCE, kResult);
  const std::vector<unsigned char> bytes = receive(st);
  const WorkerInfo& from = workers_.at(static_cast<std::size_t>(st.MPI_SOURCE - 1));
  wire::Reader in(bytes);
  calibration::RunCompletion c = get_completion(in, rank_label(from.rank, from.host));
  const auto it = task_worker_.find(c.task);
  DEMCAL_ASSERT(it != task_worker_.end() && it->second == st.MPI_SOURCE,
                "a result for a run that rank was not given");
  task_worker_.erase(it);
  --in_flight_.at(static_cast<std::size_t>(st.MPI_SOURCE - 1));
  return c;
}

MpiExecutor::MpiExecutor(MpiSession& session, const calibration::Simulator& simulator)
    : owned_(std::make_unique<MpiPool>(session, simulator_identity(simulator))),
      pool_(owned_.get()), workers_own_(true) {}

MpiExecutor::MpiExecutor(MpiPool& pool, const calibration::SimulatorSource* own)
    : pool_(&pool), own_(own) {}

MpiExecutor::~MpiExecutor() {
  if (owned_) return; // the pool's destruction waits for the runs in flight
  try {
    // A shared pool: this executor's runs in flight are received before it goes (their
    // completions would otherwise reach the next batch's executor), and dropped, as a local
    // executor drops them.
    for (; in_flight_ > 0; --in_flight_)
      (void)pool_->wait();
  } catch (...) {
    MPI_Abort(MPI_COMM_WORLD, 3);
  }
}

void MpiExecutor::submit(calibration::RunTask task) {
  std::uint32_t simulator = 0;
  if (task.simulator)
    simulator = pool_->index_of(*task.simulator);
  else if (!workers_own_) {
    DEMCAL_ASSERT(own_ != nullptr, "a run without a simulator on an executor without one");
    simulator = pool_->index_of(*own_);
  }
  pool_->submit(simulator, task);
  ++in_flight_;
}

calibration::RunCompletion MpiExecutor::wait() {
  DEMCAL_ASSERT(in_flight_ > 0, "waiting for a run with none in flight");
  calibration::RunCompletion c = pool_->wait();
  --in_flight_;
  return c;
}

// ---- worker ranks -------------------------------------------------------------------------------

namespace {

// A simulator a worker knows: built (`simulator`), or the reason it could not be.
struct KnownSimulator {
  std::unique_ptr<calibration::Simulator> built;
  calibration::SimulatorSource source;
  std::string error;
};

void hello_ready(MpiSession& session, const std::string& identity,
                 const calibration::ParallelChoice& choice) {
  wire::Writer hello;
  hello.put(session.host());
  hello.put(static_cast<std::uint8_t>(1));
  hello.put(identity);
  hello.put(static_cast<std::int32_t>(choice.jobs));
  hello.put(static_cast<std::int32_t>(choice.threads_per_run));
  hello.put(static_cast<std::uint32_t>(choice.cores));
  send(hello, 0, kHello);
}

// The worker's loop: `own` (may be null) is simulator number 0; `registry` (may be null) builds
// the described ones.
void serve(MpiSession& session, const calibration::Simulator* own,
           const calibration::SimulatorRegistry* registry,
           const calibration::ParallelChoice& choice) {
  const std::string where = rank_label(session.rank(), session.host());
  std::map<std::uint32_t, KnownSimulator> known;
  if (own) known[0].source.simulator = own;
  calibration::LocalExecutor pool(choice.jobs);
  int in_flight = 0;
  bool stopping = false;
  Backoff backoff;
  auto send_completion = [](const calibration::RunCompletion& c) {
    wire::Writer out;
    put_completion(out, c);
    send(out, 0, kResult);
  };
  for (;;) {
    bool active = false;
    MPI_Status st;
    // Definitions, tasks and the stop message come from rank 0 in the order it sent them (MPI
    // keeps the order between two ranks), so a stop is never overtaken by a task sent before it,
    // nor a task by its simulator's definition.
    while (!stopping && probe(0, MPI_ANY_TAG, &st)) {
      active = true;
      const std::vector<unsigned char> bytes = receive(st);
      if (st.MPI_TAG == kStop) {
        stopping = true;
        break;
      }
      wire::Reader in(bytes);
      if (st.MPI_TAG == kDefine) {
        const auto number = in.get<std::uint32_t>();
        const std::string identity = in.get_string();
        const std::string text = in.get_string();
        in.finish();
        DEMCAL_ASSERT(registry != nullptr && number > 0, "a simulator described to a worker that "
                                                         "serves its own");
        KnownSimulator& k = known[number];
        try {
          k.source.source = nlohmann::json::parse(text);
          k.built = registry->make(JsonNode(k.source.source, "the simulator rank 0 sent"));
          k.source.simulator = k.built.get();
          const std::string mine = simulator_identity(*k.built);
          if (mine != identity)
            k.error = where + " built another " + k.built->kind() + " simulator than rank 0 from " +
                      "its description (identity " + mine.substr(0, 12) + " against " +
                      identity.substr(0, 12) +
                      "): every rank must read the same input files and the same demcal version";
        } catch (const std::exception& e) {
          k.error = where + ": cannot build the simulator rank 0 described: " + e.what();
        }
        continue;
      }
      DEMCAL_ASSERT(st.MPI_TAG == kTask, "an unexpected message from rank 0");
      const auto number = in.get<std::uint32_t>();
      calibration::RunTask t;
      t.task = static_cast<std::size_t>(in.get<std::uint64_t>());
      t.seed = in.get<std::int64_t>();
      for (auto n = in.get<std::uint64_t>(); n > 0; --n) {
        std::string name = in.get_string();
        t.parameters[std::move(name)] = in.get<double>();
      }
      in.finish();
      const auto k = known.find(number);
      DEMCAL_ASSERT(k != known.end(), "a run of a simulator rank 0 did not describe");
      if (!k->second.error.empty()) {
        // Answered at once: a simulator this rank cannot build computes nothing.
        calibration::RunCompletion c;
        c.task = t.task;
        c.error = std::make_exception_ptr(InputError(k->second.error));
        send_completion(c);
        continue;
      }
      t.simulator = &k->second.source;
      pool.submit(std::move(t));
      ++in_flight;
    }
    while (auto done = pool.try_wait()) {
      active = true;
      send_completion(*done);
      --in_flight;
    }
    if (stopping && in_flight == 0) break;
    if (active)
      backoff.reset();
    else
      backoff.pause();
  }
  session.mark_finished();
}

} // namespace

void serve_runs(MpiSession& session, const calibration::Simulator& simulator,
                const calibration::ParallelChoice& choice) {
  DEMCAL_ASSERT(!session.primary(), "rank 0 does not serve runs");
  hello_ready(session, simulator_identity(simulator), choice);
  serve(session, &simulator, nullptr, choice);
}

void serve_described_runs(MpiSession& session, const calibration::SimulatorRegistry& registry,
                          const calibration::ParallelChoice& choice) {
  DEMCAL_ASSERT(!session.primary(), "rank 0 does not serve runs");
  hello_ready(session, "", choice);
  serve(session, nullptr, &registry, choice);
}

void decline(MpiSession& session, bool input_error, const std::string& message) {
  DEMCAL_ASSERT(!session.primary(), "rank 0 does not decline");
  wire::Writer hello;
  hello.put(session.host());
  hello.put(static_cast<std::uint8_t>(0));
  hello.put(static_cast<std::uint8_t>(input_error ? 1 : 0));
  hello.put(message);
  send(hello, 0, kHello);
  // Rank 0 answers every hello with a stop, the declined ones included.
  receive(wait_for(0, kStop));
  session.mark_finished();
}

} // namespace demcal::cluster
