// Dashboard: the learner's read-only live web page and its JSON, Prometheus and health
// endpoints (SPEC 7 `--http ADDR:PORT`), served with cpp-httplib on threads of its own.
//
//   /             the page: learning curve, workers, the greedy policy on the grid with
//                 V(s) as a heat map, the exact gap, the run's options (Chart.js inlined:
//                 the page needs nothing but this server)
//   /api/run      what is trained, the options in the config-file format
//   /api/stats    the learner's counters (every one of kRunCounters, by name), gauges, the
//                 refusals line of the text forms and the last exact score
//   /api/curve?since=N   the curve points recorded since point N (see CurveHistory)
//   /api/workers  the registered workers: steps/s, pushes, rejected, last heard
//   /api/policy?passenger=P&destination=D&delivered=K   the current weights' greedy
//                 action, action probabilities and V(s) on the 25 cells of that situation
//   /metrics      Prometheus text format (prometheus_metrics.h)
//   /healthz      "ok" while serving
// Every other method than GET and HEAD is answered 405. The address must be loopback
// unless DashboardOptions::exposure says otherwise, and then only with CURVE on.
//
// Thread safety: the Dashboard reads the service only through its thread-safe accessors
// (stats(), workers(), server()); its own threads (the HTTP pool and a sampler that
// records a curve point per exact check) stop and are joined in the destructor. The
// service must outlive the Dashboard.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "common/base/status.h"
#include "learner/service/learner_service.h"

namespace taxirl {

struct DashboardOptions {
  // Host name or address to listen on; "localhost", 127.0.0.0/8 and ::1 are loopback.
  std::string host = "127.0.0.1";
  // TCP port; 0 picks a free one (Dashboard::port() says which).
  int port = 8080;
  // kAnyAddress lets a non-loopback host be used (the --http-public flag); the learner
  // must then have CURVE on, so that the dashboard never runs beside an open learner.
  enum class Exposure { kLoopbackOnly, kAnyAddress };
  Exposure exposure = Exposure::kLoopbackOnly;
};

// "127.0.0.1:8080", "localhost:0", "[::1]:8080", "0.0.0.0:8080" -> host and port.
Result<DashboardOptions> ParseHttpAddress(std::string_view text);
bool IsLoopbackHost(std::string_view host);
// Whether `options` may be served by a learner whose CURVE is on or off; the message
// names --http and --http-public.
Status CheckDashboardExposure(const DashboardOptions& options, bool curve_on);

class Dashboard {
 public:
  // Binds options.host:options.port and starts serving `service`. `run_options` is shown
  // as the run's options (the config-file text of the effective options).
  static Result<std::unique_ptr<Dashboard>> Start(const DashboardOptions& options,
                                                  const LearnerService& service,
                                                  std::string run_options);
  ~Dashboard();
  Dashboard(const Dashboard&) = delete;
  Dashboard& operator=(const Dashboard&) = delete;

  int port() const;
  std::string url() const;  // "http://127.0.0.1:8080/"

 private:
  struct State;
  explicit Dashboard(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace taxirl
