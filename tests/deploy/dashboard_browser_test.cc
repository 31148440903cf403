// The learner's live dashboard during a real run: a taxi-learner with two
// workers on loopback, its HTTP endpoints read with an HTTP client, /metrics checked by
// Prometheus's promtool, and the page loaded in headless Chromium twice: the curve, the
// workers table and the grid are in the DOM, the curve grows, the console stays silent,
// and a screenshot is saved (build/tests/dashboard.png). The second worker's id is markup
// (kMarkupId): the page shows it as text and loses nothing to it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

#include "tests/testing/process.h"
#include "tests/testing/program.h"

namespace {

using std::chrono::seconds;
using ::taxirl::testutil::BackgroundProcess;
using ::taxirl::testutil::ProgramResult;
using ::taxirl::testutil::RunProgram;
using ::taxirl::testutil::WaitFor;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kBinaryDir = TAXIRL_BINARY_DIR;
const std::string kLearner = kBinaryDir + "/learner/taxi-learner";
const std::string kWorker = kBinaryDir + "/worker/taxi-worker";
const std::string kTaxi = kBinaryDir + "/deploy/taxi";
const std::filesystem::path kChromium = "/usr/bin/chromium";
const std::filesystem::path kPromtool = "/usr/bin/promtool";
// Generous: the machine may be busy compiling; every wait ends as soon as its condition holds.
constexpr auto kStartTimeout = seconds(60);
// A worker id is whatever the peer sent; this one would open a comment and a script if the
// page embedded it as it is.
const std::string kMarkupId = "x<!--<script>alert(1)</script>";

// The port of "taxi-learner: dashboard at http://127.0.0.1:PORT/" in a log, or 0.
int DashboardPort(const std::string& log) {
  std::smatch match;
  if (!std::regex_search(log, match, std::regex(R"(dashboard at http://127\.0\.0\.1:(\d+)/)"))) {
    return 0;
  }
  return std::stoi(match[1]);
}

class DashboardTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_FALSE(folder_.empty()); }
  BackgroundProcess* Start(const std::vector<std::string>& argv) { return processes_.Start(argv); }

  // A learner on classic that keeps training (no stop when solved, no step limit) with a
  // dashboard on a free port, and two workers, "worker-1" and kMarkupId; returns the
  // dashboard's port.
  int StartRun() {
    const std::string endpoint = "ipc://" + (folder_ / "learner.sock").string();
    learner_ = Start({kLearner,
                      "--game",
                      "classic",
                      "--seed",
                      "1",
                      "--bind",
                      endpoint,
                      "--http",
                      "127.0.0.1:0",
                      "--stop-when-solved",
                      "no",
                      "--max-steps",
                      "0",
                      "--max-seconds",
                      "300",
                      "--eval-interval",
                      "25",
                      "--quiet",
                      "--json",
                      "--progress-interval",
                      "0"});
    int port = 0;
    EXPECT_TRUE(
        WaitFor([&] { return (port = DashboardPort(learner_->Stderr())) > 0; }, kStartTimeout))
        << "the learner did not log its dashboard:\n"
        << learner_->Stderr();
    for (int seed : {1, 2}) {
      Start({kWorker, "--connect", endpoint, "--seed", std::to_string(seed), "--id",
             seed == 1 ? "worker-1" : kMarkupId, "--quiet", "--give-up-after", "30"});
    }
    return port;
  }

  // The body of GET `path` (status 200 required).
  std::string Get(int port, const std::string& path) {
    httplib::Client client("127.0.0.1", port);
    client.set_read_timeout(seconds(10));
    auto response = client.Get(path.c_str());
    if (!response) {
      ADD_FAILURE() << "GET " << path << ": " << httplib::to_string(response.error());
      return "";
    }
    EXPECT_EQ(response->status, 200) << path << ": " << response->body;
    return response->body;
  }
  nlohmann::json GetJson(int port, const std::string& path) {
    const std::string body = Get(port, path);
    return nlohmann::json::parse(body, nullptr, /*allow_exceptions=*/false);
  }

  // Runs headless Chromium on the page; returns its result (stdout: the DOM with
  // --dump-dom). A fresh profile each time, nothing fetched but the page.
  ProgramResult Chromium(int port, const std::vector<std::string>& what) {
    const std::string profile = (folder_ / ("profile-" + std::to_string(++browsers_))).string();
    std::vector<std::string> argv = {
        kChromium.string(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--user-data-dir=" + profile, "--enable-logging=stderr", "--v=0",
        "--window-size=1280,1150",
        // Lets the page's timers and first polls run.
        "--virtual-time-budget=3000"};
    argv.insert(argv.end(), what.begin(), what.end());
    argv.push_back("http://127.0.0.1:" + std::to_string(port) + "/");
    return RunProgram(argv, {}, seconds(150));
  }

  ::taxirl::testutil::TestProcesses processes_{"dashboard"};  // killed and reaped at the end
  const std::filesystem::path folder_ = processes_.folder();
  BackgroundProcess* learner_ = nullptr;
  int browsers_ = 0;
};

// The console lines Chromium logs for the page (console.*, uncaught errors).
std::vector<std::string> ConsoleLines(const std::string& chromium_log) {
  std::vector<std::string> lines;
  std::istringstream in(chromium_log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find(":CONSOLE") != std::string::npos) lines.push_back(line);
  }
  return lines;
}

int CountOf(const std::string& text, const std::string& what) {
  int count = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++count;
  return count;
}

int CurvePoints(const std::string& dom) {
  std::smatch match;
  return std::regex_search(dom, match, std::regex(R"(id="curve" data-points="(\d+)\")"))
             ? std::stoi(match[1])
             : -1;
}

TEST_F(DashboardTest, EndpointsServeTheRunAndMetricsPassPromtool) {
  const int port = StartRun();
  ASSERT_GT(port, 0);
  ASSERT_TRUE(WaitFor(
      [&] {
        const nlohmann::json stats = GetJson(port, "/api/stats");
        const nlohmann::json workers = GetJson(port, "/api/workers");
        return stats.is_object() && stats["evaluations"].get<int>() >= 2 && workers.is_array() &&
               workers.size() == 2 && workers[1]["pushes"].get<int>() > 0;
      },
      kStartTimeout))
      << learner_->Stderr();

  EXPECT_EQ(Get(port, "/healthz"), "ok\n");
  // The page embeds the run's state at load time in a script: the markup id is data there.
  const std::string page = Get(port, "/");
  const std::string assignment = "window.TAXIRL_INITIAL = ";
  const size_t start = page.find(assignment);
  ASSERT_NE(start, std::string::npos) << page;
  const size_t data_start = start + assignment.size();
  const std::string data = page.substr(data_start, page.find(";\n", data_start) - data_start);
  for (const char* markup : {"<!--", "<script", "</script", "<"}) {
    EXPECT_THAT(data, Not(HasSubstr(markup))) << data;
  }
  const nlohmann::json initial = nlohmann::json::parse(data, nullptr, /*allow_exceptions=*/false);
  ASSERT_TRUE(initial.is_object()) << data;
  EXPECT_EQ(initial["workers"][1]["id"], kMarkupId) << data;
  // What the learner turned away, as /api/stats gives it to the page.
  const nlohmann::json stats = GetJson(port, "/api/stats");
  for (const char* key :
       {"rejected_stale", "rejected_invalid", "rejected_outlier", "rejected_implausible",
        "malformed_frames", "registrations_refused", "refused_handshakes"}) {
    EXPECT_TRUE(stats.contains(key) && stats[key].is_number_integer()) << key << ": " << stats;
  }
  const nlohmann::json run = GetJson(port, "/api/run");
  EXPECT_EQ(run["algorithm"], "a3c");
  EXPECT_EQ(run["game"], "classic");
  EXPECT_THAT(run["options"].get<std::string>(),
              ::testing::ContainsRegex("stop-when-solved ?= ?\"?no\"?"));

  const nlohmann::json workers = GetJson(port, "/api/workers");
  EXPECT_EQ(workers[0]["id"], "worker-1");
  EXPECT_EQ(workers[1]["id"], kMarkupId);
  for (const auto& w : workers) {
    EXPECT_GT(w["env_steps"].get<int64_t>(), 0);
    EXPECT_LT(w["last_heard_seconds"].get<double>(), 5.0);
  }

  const nlohmann::json policy = GetJson(port, "/api/policy?passenger=4&destination=2");
  ASSERT_EQ(policy["cells"].size(), 25u);
  for (const auto& cell : policy["cells"]) {
    const int action = cell["action"];
    EXPECT_GE(action, 0);
    EXPECT_LT(action, 6);
    double sum = 0;
    for (double p : cell["probabilities"]) sum += p;
    EXPECT_NEAR(sum, 1.0, 1e-5);  // a float softmax
  }
  EXPECT_EQ(policy["situation"]["passenger"], 4);

  const nlohmann::json curve = GetJson(port, "/api/curve");
  ASSERT_GE(curve["points"].size(), 1u);
  const int64_t total = curve["total"];
  EXPECT_EQ(GetJson(port, "/api/curve?since=" + std::to_string(total))["points"].size(),
            0u + (GetJson(port, "/api/curve")["total"].get<int64_t>() - total));

  // Bad queries are 400s that say what they want; writes are refused.
  httplib::Client client("127.0.0.1", port);
  auto bad = client.Get("/api/policy?passenger=2&destination=2");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_THAT(bad->body, HasSubstr("required a passenger elsewhere than its destination"));
  bad = client.Get("/api/curve?since=x");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  auto post = client.Post("/api/stats", "{}", "application/json");
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 405);

  const std::string metrics = Get(port, "/metrics");
  EXPECT_THAT(metrics, HasSubstr("taxirl_workers_alive 2\n"));
  EXPECT_THAT(metrics, HasSubstr("taxirl_worker_env_steps_per_second{worker=\"worker-1\"}"));
  if (std::filesystem::exists(kPromtool)) {
    const std::filesystem::path file = folder_ / "metrics.txt";
    std::ofstream(file) << metrics;
    const ProgramResult check =
        RunProgram({"/bin/sh", "-c", kPromtool.string() + " check metrics < " + file.string()});
    EXPECT_EQ(check.exit_code, 0) << check.out << check.err;
    EXPECT_EQ(check.out + check.err, "") << "promtool's lint found problems";
  } else {
    ADD_FAILURE() << "promtool is missing: apt-get install prometheus (deploy/install-deps.sh)";
  }

  // The learner stops on SIGINT as usual, the dashboard with it.
  learner_->Signal(SIGINT);
  EXPECT_TRUE(learner_->ExitsCleanly(seconds(60))) << learner_->Stderr();
  const nlohmann::json report = nlohmann::json::parse(learner_->Stdout(), nullptr, false);
  EXPECT_EQ(report["stop_reason"], "interrupted") << learner_->Stdout();
}

TEST_F(DashboardTest, HeadlessChromiumShowsCurveWorkersAndGridAndTheCurveGrows) {
  if (!std::filesystem::exists(kChromium)) {
    GTEST_SKIP() << "chromium is not installed (deploy/install-deps.sh installs it)";
  }
  const int port = StartRun();
  ASSERT_GT(port, 0);
  ASSERT_TRUE(WaitFor(
      [&] {
        const nlohmann::json workers = GetJson(port, "/api/workers");
        return workers.is_array() && workers.size() == 2 &&
               GetJson(port, "/api/curve")["total"].get<int64_t>() >= 2;
      },
      kStartTimeout))
      << learner_->Stderr();

  const ProgramResult first = Chromium(port, {"--dump-dom"});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const int first_points = CurvePoints(first.out);
  EXPECT_GE(first_points, 2) << first.out;
  // The workers table, the 25 cells of the grid with their arrows, the figures.
  EXPECT_EQ(CountOf(first.out, "<tr class=\"worker\">"), 2) << first.out;
  EXPECT_THAT(first.out, HasSubstr("<td>worker-1</td>"));
  EXPECT_THAT(first.out, HasSubstr("<td>x&lt;!--&lt;script&gt;alert(1)&lt;/script&gt;</td>"));
  EXPECT_EQ(CountOf(first.out, "<g class=\"cell\""), 25) << first.out;
  EXPECT_GE(CountOf(first.out, "class=\"wall\""), 6);  // the map's inner walls
  EXPECT_THAT(first.out, Not(HasSubstr("<div id=\"gap\">-</div>")));
  EXPECT_THAT(first.out,
              ::testing::ContainsRegex(
                  "<div id=\"refusals\" class=\"muted\">rejected [0-9]+ stale, [0-9]+ invalid "
                  "\\([0-9]+ norm outliers, [0-9]+ not of a softmax policy\\); [0-9]+ malformed "
                  "frames; refused [0-9]+ registrations, [0-9]+ handshakes</div>"))
      << first.out;
  EXPECT_THAT(first.out, HasSubstr("<div id=\"errors\"></div>")) << "the page reported errors";
  EXPECT_THAT(ConsoleLines(first.err), ::testing::IsEmpty());

  // Later, a longer curve (the learner records a point per exact check).
  const int64_t total = GetJson(port, "/api/curve")["total"];
  ASSERT_TRUE(
      WaitFor([&] { return GetJson(port, "/api/curve")["total"].get<int64_t>() > total + 2; },
              kStartTimeout));
  const std::filesystem::path screenshot = folder_ / "dashboard.png";
  const ProgramResult second =
      Chromium(port, {"--dump-dom", "--screenshot=" + screenshot.string()});
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_GT(CurvePoints(second.out), first_points) << second.out;
  EXPECT_THAT(second.out, HasSubstr("<div id=\"errors\"></div>"));
  EXPECT_THAT(ConsoleLines(second.err), ::testing::IsEmpty());

  // The screenshot, kept in the build folder for a person to look at.
  ASSERT_TRUE(std::filesystem::exists(screenshot)) << second.err;
  std::ifstream png(screenshot, std::ios::binary);
  char magic[8] = {};
  png.read(magic, sizeof(magic));
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  EXPECT_GT(std::filesystem::file_size(screenshot), 20'000u);  // a drawn page, not a blank one
  std::filesystem::copy_file(screenshot, kBinaryDir + "/tests/dashboard.png",
                             std::filesystem::copy_options::overwrite_existing);
}

TEST_F(DashboardTest, TaxiTrainPassesHttpToTheLearnerItLaunches) {
  BackgroundProcess* train =
      Start({kTaxi, "train", "--workers", "1", "--game", "classic", "--http", "127.0.0.1:0",
             "--stop-when-solved", "no", "--max-seconds", "300", "--quiet"});
  int port = 0;
  ASSERT_TRUE(WaitFor([&] { return (port = DashboardPort(train->Stderr())) > 0; }, kStartTimeout))
      << train->Stderr();
  EXPECT_EQ(Get(port, "/healthz"), "ok\n");
  EXPECT_EQ(GetJson(port, "/api/run")["game"], "classic");
  train->Signal(SIGINT);
  EXPECT_TRUE(train->ExitsCleanly(seconds(60))) << train->Stderr();
}

TEST_F(DashboardTest, NonLoopbackNeedsTheFlagAndCurveAndInProcessHasNoDashboard) {
  ProgramResult r = RunProgram({kLearner, "--game", "classic", "--http", "0.0.0.0:0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--http: required a loopback address"));
  r = RunProgram({kLearner, "--game", "classic", "--http", "0.0.0.0:0", "--http-public"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--http-public: required the learner's CURVE on"));
  r = RunProgram({kLearner, "--game", "classic", "--http", "localhost"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--http: required ADDRESS:PORT"));
  r = RunProgram({kTaxi, "train", "--in-process", "--http", "127.0.0.1:0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--http: applies to distributed training only"));
}

}  // namespace
