#include "learner/presentation/dashboard.h"

#include <arpa/inet.h>
#include <httplib.h>
#include <pthread.h>

#include <charconv>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "common/base/json_text.h"
#include "common/net/actor_critic_net.h"
#include "learner/dashboard_assets.h"
#include "learner/presentation/curve_history.h"
#include "learner/presentation/prometheus_metrics.h"
#include "learner/tabular/tabular_solve.h"

namespace taxirl {
namespace {

using Json = nlohmann::ordered_json;

// How often the sampler looks for a new exact check, and how many HTTP threads serve: a
// browser keeps up to six connections alive and the page fetches four things at once, so
// fewer threads than that leave requests queued behind idle keep-alive connections.
constexpr std::chrono::milliseconds kSamplePeriod{100};
constexpr size_t kHttpThreads = 8;
// An idle keep-alive connection gives its thread back after this long.
constexpr time_t kKeepAliveSeconds = 1;
// The situation the page shows first: the passenger waiting at R, bound for B (the
// longest trip on the map, as the learner's text report draws it).
constexpr GridSituation kFirstSituation{0, 3, 0};

Json StatsJson(const LearnerStats& s) {
  Json json;
  json["version"] = s.version;
  json["workers_alive"] = s.workers_alive;
  AddCountsToJson(s, &json);
  json["refusals"] = RefusalsLine(s);
  json["seconds"] = s.seconds;
  json["steps_per_second"] = s.steps_per_second;
  json["score"] = s.score.score;
  json["optimal_score"] = s.score.optimal_score;
  json["gap"] = s.score.gap;
  json["optimal_action_share"] = s.score.optimal_action_share;
  json["solved"] = s.score.solved;
  json["sampled_return"] = s.sampled_return ? Json(*s.sampled_return) : Json(nullptr);
  json["finished"] = s.finished;
  json["stop_reason"] = s.stop_reason;
  return json;
}

Json WorkersJson(const std::vector<WorkerActivity>& workers, Clock::TimePoint now) {
  Json json = Json::array();
  for (const WorkerActivity& w : workers) {
    json.push_back(
        {{"id", w.id},
         {"seed", w.seed},
         {"steps_per_second", w.steps_per_second},
         {"pushes", w.pushes},
         {"rejected", w.rejected},
         {"env_steps", w.env_steps},
         {"last_heard_seconds", std::chrono::duration<double>(now - w.last_heard).count()}});
  }
  return json;
}

Json CurveJson(const CurveHistory& history, int64_t first) {
  Json points = Json::array();
  for (const CurvePoint& p : history.PointsFrom(first)) {
    points.push_back({{"sequence", p.sequence},
                      {"seconds", p.seconds},
                      {"env_steps", p.env_steps},
                      {"updates", p.updates},
                      {"score", p.score},
                      {"gap", p.gap},
                      {"optimal_action_share", p.optimal_action_share},
                      {"sampled_return", p.sampled_return},
                      {"steps_per_second", p.steps_per_second}});
  }
  return {{"total", history.total()}, {"points", std::move(points)}};
}

// The greedy action, the action probabilities and the critic's V(s) (in game rewards) of
// the current weights on the 25 cells of `situation`.
Json PolicyJson(const LearnerService& service, const GridSituation& situation) {
  Eigen::VectorXf weights;
  const int64_t version = service.server().CopyWeights(&weights);
  const TrainOptions& options = service.train_options();
  ActorCriticNet net(options.network_shape(), kGridSize * kGridSize);
  net.SetParameters(std::span<const float>(weights.data(), weights.size()));
  std::vector<int> states;
  for (int row = 0; row < kGridSize; ++row) {
    for (int col = 0; col < kGridSize; ++col) states.push_back(situation.StateAt(row, col));
  }
  net.Forward(states);
  Json cells = Json::array();
  float probabilities[kNumActions];
  for (int cell = 0; cell < static_cast<int>(states.size()); ++cell) {
    const ActionMask mask = PolicyMask(states[cell], options.masking);
    MaskedSoftmax(net.output(cell), mask, probabilities);
    cells.push_back(
        {{"row", cell / kGridSize},
         {"col", cell % kGridSize},
         {"state", states[cell]},
         {"action", GreedyAction(net.output(cell), mask)},
         // The critic learns scaled returns; shown in the game's rewards.
         {"value", net.value(cell) / options.reward_scale},
         {"probabilities", std::vector<float>(probabilities, probabilities + kNumActions)}});
  }
  Json map = Json::array();
  for (std::string_view line : kMap) map.push_back(line);
  return {{"version", version},
          {"situation",
           {{"passenger", situation.passenger},
            {"destination", situation.destination},
            {"delivered", situation.delivered}}},
          {"cells", std::move(cells)},
          {"map", std::move(map)}};
}

// passenger, destination and delivered from the query; defaults from kFirstSituation.
Result<GridSituation> SituationFromQuery(const httplib::Request& request, const GameConfig& game) {
  GridSituation situation = kFirstSituation;
  for (auto [name, field] : {std::pair{"passenger", &situation.passenger},
                             std::pair{"destination", &situation.destination},
                             std::pair{"delivered", &situation.delivered}}) {
    if (!request.has_param(name)) continue;
    const std::string text = request.get_param_value(name);
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), *field);
    if (error != std::errc() || end != text.data() + text.size()) {
      return Status::InvalidArgument(std::string(name) + ": required a whole number, got '" + text +
                                     "'");
    }
  }
  if (Status status = situation.Validate(game, ""); !status.ok()) return status;
  return situation;
}

void SendJson(httplib::Response& response, const Json& json) {
  response.set_content(JsonText(json), "application/json");
}

std::string_view Asset(const unsigned char* bytes, size_t size) {
  return std::string_view(reinterpret_cast<const char*>(bytes), size);
}

}  // namespace

struct Dashboard::State {
  const LearnerService& service;
  DashboardOptions options;
  Json run;
  std::string page_head;  // the page up to the initial state
  std::string page_tail;  // and after it
  CurveHistory history;
  httplib::Server http;
  int port = 0;
  std::thread http_thread;
  std::thread sampler_thread;
  std::mutex stop_mutex;  // guards stopping
  std::condition_variable stop_changed;
  bool stopping = false;

  State(const LearnerService& s, const DashboardOptions& o) : service(s), options(o) {}

  void Sample();
  void Route();
  std::string Page();
};

void Dashboard::State::Sample() {
  pthread_setname_np(pthread_self(), "dashboard-curve");
  int64_t evaluations = 0;
  LearnerStats previous;
  std::unique_lock<std::mutex> lock(stop_mutex);
  while (!stop_changed.wait_for(lock, kSamplePeriod, [this] { return stopping; })) {
    const LearnerStats s = service.stats();
    if (s.evaluations == evaluations) continue;
    evaluations = s.evaluations;
    const double seconds = s.seconds - previous.seconds;
    history.Add(CurvePoint{
        .seconds = s.seconds,
        .env_steps = s.env_steps,
        .updates = s.updates,
        .score = s.score.score,
        .gap = s.score.gap,
        .optimal_action_share = s.score.optimal_action_share,
        .sampled_return = s.sampled_return.value_or(NAN),
        .steps_per_second =
            seconds > 0 ? static_cast<double>(s.env_steps - previous.env_steps) / seconds : 0.0});
    previous = s;
  }
}

std::string Dashboard::State::Page() {
  Json initial = {{"run", run},
                  {"stats", StatsJson(service.stats())},
                  {"workers", WorkersJson(service.workers(), service.clock().Now())},
                  {"curve", CurveJson(history, 0)},
                  {"policy", PolicyJson(service, kFirstSituation)}};
  return page_head + ScriptJsonText(initial) + page_tail;
}

void Dashboard::State::Route() {
  http.new_task_queue = [] { return new httplib::ThreadPool(kHttpThreads); };
  http.set_keep_alive_timeout(kKeepAliveSeconds);
  // Named threads, so that top -H and the benchmark can tell the dashboard's CPU apart.
  http.set_pre_routing_handler([](const httplib::Request&, httplib::Response&) {
    thread_local const bool named = pthread_setname_np(pthread_self(), "dashboard-http") == 0;
    (void)named;
    return httplib::Server::HandlerResponse::Unhandled;
  });
  http.set_default_headers({{"Cache-Control", "no-store"},
                            {"X-Content-Type-Options", "nosniff"},
                            {"Content-Security-Policy",
                             "default-src 'none'; script-src 'unsafe-inline'; style-src "
                             "'unsafe-inline'; connect-src 'self'; img-src data:"}});
  http.Get("/", [this](const httplib::Request&, httplib::Response& response) {
    response.set_content(Page(), "text/html; charset=utf-8");
  });
  http.Get("/api/run", [this](const httplib::Request&, httplib::Response& response) {
    SendJson(response, run);
  });
  http.Get("/api/stats", [this](const httplib::Request&, httplib::Response& response) {
    SendJson(response, StatsJson(service.stats()));
  });
  http.Get("/api/workers", [this](const httplib::Request&, httplib::Response& response) {
    SendJson(response, WorkersJson(service.workers(), service.clock().Now()));
  });
  http.Get("/api/curve", [this](const httplib::Request& request, httplib::Response& response) {
    int64_t since = 0;
    if (request.has_param("since")) {
      const std::string text = request.get_param_value("since");
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), since);
      if (error != std::errc() || end != text.data() + text.size() || since < 0) {
        response.status = 400;
        response.set_content("since: required a whole number >= 0, got '" + text + "'\n",
                             "text/plain");
        return;
      }
    }
    SendJson(response, CurveJson(history, since));
  });
  http.Get("/api/policy", [this](const httplib::Request& request, httplib::Response& response) {
    Result<GridSituation> situation = SituationFromQuery(request, service.train_options().game);
    if (!situation.ok()) {
      response.status = 400;
      response.set_content(situation.status().message() + "\n", "text/plain");
      return;
    }
    SendJson(response, PolicyJson(service, *situation));
  });
  http.Get("/metrics", [this](const httplib::Request&, httplib::Response& response) {
    response.set_content(
        PrometheusMetrics(service.stats(), service.workers(), service.clock().Now()),
        "text/plain; version=0.0.4; charset=utf-8");
  });
  http.Get("/healthz", [](const httplib::Request&, httplib::Response& response) {
    response.set_content("ok\n", "text/plain");
  });
  const auto read_only = [](const httplib::Request&, httplib::Response& response) {
    response.status = 405;
    response.set_header("Allow", "GET, HEAD");
    response.set_content("the dashboard is read-only\n", "text/plain");
  };
  http.Post(".*", read_only);
  http.Put(".*", read_only);
  http.Patch(".*", read_only);
  http.Delete(".*", read_only);
  http.Options(".*", read_only);
}

Result<DashboardOptions> ParseHttpAddress(std::string_view text) {
  const auto bad = [&] {
    return Status::InvalidArgument(
        "http: required ADDRESS:PORT (127.0.0.1:8080, [::1]:8080), got '" + std::string(text) +
        "'");
  };
  const size_t colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0) return bad();
  DashboardOptions options;
  std::string_view host = text.substr(0, colon);
  if (host.front() == '[') {
    if (host.size() < 3 || host.back() != ']') return bad();
    host = host.substr(1, host.size() - 2);
  } else if (host.find(':') != std::string_view::npos) {
    return bad();  // an IPv6 address needs its brackets
  }
  const std::string_view port = text.substr(colon + 1);
  const auto [end, error] = std::from_chars(port.data(), port.data() + port.size(), options.port);
  if (port.empty() || error != std::errc() || end != port.data() + port.size() ||
      options.port < 0 || options.port > 65535) {
    return Status::InvalidArgument("http: required a port in [0, 65535], got '" +
                                   std::string(port) + "'");
  }
  options.host = std::string(host);
  return options;
}

bool IsLoopbackHost(std::string_view host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr address{};
  const std::string text(host);
  return inet_pton(AF_INET, text.c_str(), &address) == 1 && (ntohl(address.s_addr) >> 24) == 127;
}

Status CheckDashboardExposure(const DashboardOptions& options, bool curve_on) {
  if (IsLoopbackHost(options.host)) return Status::Ok();
  if (options.exposure != DashboardOptions::Exposure::kAnyAddress) {
    return Status::InvalidArgument(
        "http: required a loopback address (127.0.0.1, ::1, localhost) "
        "unless --http-public is given, got " +
        options.host);
  }
  if (!curve_on) {
    return Status::InvalidArgument(
        "http-public: required the learner's CURVE on (--curve-key, "
        "--curve-allowed) to serve the dashboard on " +
        options.host + ", got plain TCP");
  }
  return Status::Ok();
}

Result<std::unique_ptr<Dashboard>> Dashboard::Start(const DashboardOptions& options,
                                                    const LearnerService& service,
                                                    std::string run_options) {
  auto state = std::make_unique<State>(service, options);
  const TrainOptions& train = service.train_options();
  state->run = {
      {"summary", std::string(AlgorithmName(train.algorithm)) + " on " + train.game.Describe() +
                      ", learner at " + service.endpoint()},
      {"algorithm", AlgorithmName(train.algorithm)},
      {"game", GameName(train.game.game)},
      {"options", std::move(run_options)},
      {"situation",
       {{"passenger", kFirstSituation.passenger}, {"destination", kFirstSituation.destination}}},
      {"max_delivered", train.game.game == Game::kClassic ? 0 : kThreePassengerDeliveries - 1}};
  std::string page(Asset(assets::kDashboardPage, sizeof(assets::kDashboardPage)));
  const std::string chart_marker = "/*TAXIRL_CHART_JS*/";
  const std::string initial_marker = "/*TAXIRL_INITIAL*/";
  page.replace(page.find(chart_marker), chart_marker.size(),
               Asset(assets::kChartJs, sizeof(assets::kChartJs)));
  const size_t initial = page.find(initial_marker);
  state->page_head = page.substr(0, initial);
  state->page_tail = page.substr(initial + initial_marker.size());

  state->Route();
  if (options.port == 0) {
    state->port = state->http.bind_to_any_port(options.host);
  } else if (state->http.bind_to_port(options.host, options.port)) {
    state->port = options.port;
  } else {
    state->port = -1;
  }
  if (state->port < 0) {
    return Status::IoError("http: cannot listen on " + options.host + ":" +
                           std::to_string(options.port) + " (in use, or not an address here)");
  }
  State* raw = state.get();
  state->http_thread = std::thread([raw] { raw->http.listen_after_bind(); });
  state->sampler_thread = std::thread([raw] { raw->Sample(); });
  // stop() only reaches a server that is running: wait for it, so that the destructor
  // cannot miss a server still starting.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!state->http.is_running() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return std::unique_ptr<Dashboard>(new Dashboard(std::move(state)));
}

Dashboard::Dashboard(std::unique_ptr<State> state) : state_(std::move(state)) {}

Dashboard::~Dashboard() {
  {
    std::lock_guard<std::mutex> lock(state_->stop_mutex);
    state_->stopping = true;
  }
  state_->stop_changed.notify_all();
  state_->http.stop();
  state_->http_thread.join();
  state_->sampler_thread.join();
}

int Dashboard::port() const { return state_->port; }

std::string Dashboard::url() const {
  const std::string& host = state_->options.host;
  const bool v6 = host.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + host + "]" : host) + ":" + std::to_string(state_->port) + "/";
}

}  // namespace taxirl
