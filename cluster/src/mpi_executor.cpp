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
#include "wire.hpp"

namespace demcal::cluster {

namespace {

// Message tags. A hello goes from each worker to rank 0 once; tasks and the stop message from rank
// 0 to a worker; results from a worker to rank 0.
constexpr int kHello = 1, kTask = 2, kResult = 3, kStop = 4;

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

// ---- MpiExecutor (rank 0) -----------------------------------------------------------------------

MpiExecutor::MpiExecutor(MpiSession& session, const calibration::Simulator& simulator)
    : session_(session) {
  DEMCAL_ASSERT(session.primary(), "the MPI executor runs on rank 0");
  if (session.size() < 2)
    throw InputError("--executor mpi needs at least 2 MPI ranks (rank 0 owns the store, the others "
                     "run simulations); this job has 1: start it with mpirun -np K or srun");
  const std::string identity = simulator_identity(simulator);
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
    if (theirs != identity && problem.empty())
      problem = rank_label(r, w.host) + " built another " + simulator.kind() +
                " simulator than rank 0 (identity " + theirs.substr(0, 12) + " against " +
                identity.substr(0, 12) +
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
  for (const WorkerInfo& w : workers_)
    slots_ += w.slots;
}

MpiExecutor::~MpiExecutor() {
  try {
    for (const WorkerInfo& w : workers_)
      send(wire::Writer(), w.rank, kStop);
    // The runs in flight finish on their ranks (a simulation cannot be cancelled); their results
    // are received so that no worker blocks on a send to a rank that stopped listening.
    while (!task_worker_.empty())
      (void)wait();
  } catch (...) {
    MPI_Abort(MPI_COMM_WORLD, 3);
  }
  session_.mark_released();
}

std::string MpiExecutor::describe() const {
  std::vector<std::string> hosts;
  for (const WorkerInfo& w : workers_)
    if (std::find(hosts.begin(), hosts.end(), w.host) == hosts.end()) hosts.push_back(w.host);
  std::string s = std::to_string(workers_.size()) + " worker rank" +
                  (workers_.size() == 1 ? "" : "s") + " on " + std::to_string(hosts.size()) +
                  " host" + (hosts.size() == 1 ? "" : "s") + ", " + std::to_string(slots_) +
                  " runs at a time (";
  for (std::size_t i = 0; i < workers_.size(); ++i) {
    const WorkerInfo& w = workers_[i];
    s += (i ? "; " : "") + rank_label(w.rank, w.host) + ": " + std::to_string(w.slots) + " x " +
         std::to_string(w.threads_per_run) + " thread" + (w.threads_per_run == 1 ? "" : "s") +
         " of " + std::to_string(w.cores) + " cores";
  }
  return s + ")";
}

void MpiExecutor::submit(calibration::RunTask task) {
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
  wire::Writer w;
  w.put(static_cast<std::uint64_t>(task.task));
  w.put(task.seed);
  w.put(static_cast<std::uint64_t>(task.parameters.size()));
  for (const auto& [name, v] : task.parameters) {
    w.put(name);
    w.put(v);
  }
  send(w, workers_[best].rank, kTask);
  ++in_flight_[best];
  task_worker_[task.task] = workers_[best].rank;
}

calibration::RunCompletion MpiExecutor::wait() {
  DEMCAL_ASSERT(!task_worker_.empty(), "waiting for a run with none in flight");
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

// ---- worker ranks -------------------------------------------------------------------------------

void serve_runs(MpiSession& session, const calibration::Simulator& simulator,
                const calibration::ParallelChoice& choice) {
  DEMCAL_ASSERT(!session.primary(), "rank 0 does not serve runs");
  {
    wire::Writer hello;
    hello.put(session.host());
    hello.put(static_cast<std::uint8_t>(1));
    hello.put(simulator_identity(simulator));
    hello.put(static_cast<std::int32_t>(choice.jobs));
    hello.put(static_cast<std::int32_t>(choice.threads_per_run));
    hello.put(static_cast<std::uint32_t>(choice.cores));
    send(hello, 0, kHello);
  }
  calibration::LocalExecutor pool(simulator, choice.jobs);
  int in_flight = 0;
  bool stopping = false;
  Backoff backoff;
  for (;;) {
    bool active = false;
    MPI_Status st;
    // Tasks and the stop message come from rank 0 in the order it sent them (MPI keeps the order
    // between two ranks), so a stop is never overtaken by a task sent before it.
    while (!stopping && probe(0, MPI_ANY_TAG, &st)) {
      active = true;
      const std::vector<unsigned char> bytes = receive(st);
      if (st.MPI_TAG == kStop) {
        stopping = true;
        break;
      }
      DEMCAL_ASSERT(st.MPI_TAG == kTask, "an unexpected message from rank 0");
      wire::Reader in(bytes);
      calibration::RunTask t;
      t.task = static_cast<std::size_t>(in.get<std::uint64_t>());
      t.seed = in.get<std::int64_t>();
      for (auto n = in.get<std::uint64_t>(); n > 0; --n) {
        std::string name = in.get_string();
        t.parameters[std::move(name)] = in.get<double>();
      }
      in.finish();
      pool.submit(std::move(t));
      ++in_flight;
    }
    while (auto done = pool.try_wait()) {
      active = true;
      wire::Writer out;
      put_completion(out, *done);
      send(out, 0, kResult);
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
