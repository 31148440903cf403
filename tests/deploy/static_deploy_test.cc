// Static checks of deploy/, without Docker: the compose file, the Kubernetes
// manifests and the Dockerfile are checked by the tools the project installs
// (deploy/install-deps.sh: docker-compose, yamllint, python3-kubernetes), and the compose
// topology runs as plain processes with exactly the environment the compose file sets.
// A missing tool is a failure that names the package, never a skip.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/testing/files.h"
#include "tests/testing/process.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using ::taxirl::testutil::BackgroundProcess;
using ::taxirl::testutil::ChildStdio;
using ::taxirl::testutil::ProcessGroup;
using ::taxirl::testutil::ReadFile;
using Clock = std::chrono::steady_clock;
using Environment = std::map<std::string, std::string>;
using Flat = std::map<std::string, std::string>;

const fs::path kSource = TAXIRL_SOURCE_DIR;
const fs::path kBinary = TAXIRL_BINARY_DIR;
constexpr char kPython[] = "/usr/bin/python3";  // the one that sees Debian's python3-* packages
constexpr std::chrono::seconds kToolTimeout{60};
constexpr std::chrono::seconds kTrainingTimeout{180};

// ---------------------------------------------------------------------------------------
// Processes

// The test's environment without TAXIRL_* and COMPOSE_* variables, so that a developer's
// shell cannot change what is checked.
Environment CleanEnvironment() {
  Environment env;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    std::string text = *entry;
    const size_t equals = text.find('=');
    if (equals == std::string::npos) continue;
    std::string name = text.substr(0, equals);
    if (name.rfind("TAXIRL_", 0) == 0 || name.rfind("COMPOSE_", 0) == 0) continue;
    env[name] = text.substr(equals + 1);
  }
  return env;
}

std::vector<std::string> EnvironmentStrings(const Environment& env) {
  std::vector<std::string> strings;
  for (const auto& [name, value] : env) strings.push_back(name + "=" + value);
  return strings;
}

// `program` itself when it has a '/', else the first executable of that name on env's PATH.
std::string Resolve(const std::string& program, const Environment& env) {
  if (program.find('/') != std::string::npos) return program;
  auto path = env.find("PATH");
  std::stringstream dirs(path == env.end() ? "" : path->second);
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const fs::path candidate = fs::path(dir) / program;
    if (access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return program;
}

// `argv` with exactly `env`, stdout and stderr sent to files, in a process group of its own
// (a tool may start programs of its own), killed with its group and reaped when destroyed,
// so a failing test leaves nothing behind. The program is looked up on the child's PATH,
// not the test's.
std::unique_ptr<BackgroundProcess> StartChild(std::vector<std::string> argv, const Environment& env,
                                              const fs::path& out, const fs::path& err) {
  argv.at(0) = Resolve(argv.at(0), env);
  return std::make_unique<BackgroundProcess>(argv, ChildStdio::Files(out, err),
                                             EnvironmentStrings(env), ProcessGroup::kOwn);
}

// The exit status (128 + signal when killed), or nullopt if still running after `timeout`.
std::optional<int> ExitCode(BackgroundProcess& child, Clock::duration timeout) {
  const std::optional<int> status = child.Wait(timeout);
  if (!status) return std::nullopt;
  return WIFEXITED(*status) ? WEXITSTATUS(*status) : 128 + WTERMSIG(*status);
}

// A temporary folder, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "taxirl-deploy-XXXXXX").string();
    path_ = mkdtemp(pattern.data()) ? fs::path(pattern) : fs::path();
  }
  ~TempDir() {
    std::error_code ignored;
    if (!path_.empty()) fs::remove_all(path_, ignored);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

struct RunResult {
  int exit_code = -1;  // -1: did not finish in time
  std::string out;
  std::string err;
  std::string both() const { return out + err; }
};

RunResult RunTool(const std::vector<std::string>& argv, const Environment& env = CleanEnvironment(),
                  std::chrono::seconds timeout = kToolTimeout) {
  TempDir logs;
  const std::unique_ptr<BackgroundProcess> child =
      StartChild(argv, env, logs.path() / "out", logs.path() / "err");
  RunResult result;
  if (!child->started()) {
    result.err = child->exec_error();
    return result;
  }
  result.exit_code = ExitCode(*child, timeout).value_or(-1);
  result.out = child->Stdout();
  result.err = child->Stderr();
  return result;
}

std::optional<fs::path> FindOnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    fs::path candidate = fs::path(dir) / program;
    if (access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return std::nullopt;
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// `text` with its one occurrence of `from` replaced, or a failure if it is not there once.
std::string ReplaceOnce(const std::string& text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "the file no longer contains: " << from;
  EXPECT_EQ(text.find(from, at + 1), std::string::npos) << "more than once: " << from;
  if (at == std::string::npos) return text;
  return text.substr(0, at) + to + text.substr(at + from.size());
}

// ---------------------------------------------------------------------------------------
// Tools

// Success when `program` is on PATH; else a failure that names the package to install.
::testing::AssertionResult ToolInstalled(const std::string& program, const std::string& package) {
  if (FindOnPath(program)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << program << " is not installed: bash deploy/install-deps.sh installs it "
         << "(Debian package " << package << ")";
}

// Success when kPython imports the modules the manifest checks use; else a failure that
// names the packages.
::testing::AssertionResult PythonModulesInstalled() {
  if (RunTool({kPython, "-c", "import kubernetes, yaml"}).exit_code == 0) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure()
         << kPython << " cannot import kubernetes and yaml: bash deploy/install-deps.sh "
         << "installs them (Debian packages python3-kubernetes, python3-yaml)";
}

// `docker-compose config` of `file` with `overrides` as the shell's variables. An empty
// --env-file keeps a developer's deploy/.env out of it.
RunResult ComposeConfig(const fs::path& file, const Environment& overrides = {},
                        const std::vector<std::string>& extra = {}) {
  TempDir dir;
  WriteText(dir.path() / "empty.env", "");
  Environment env = CleanEnvironment();
  // No daemon is needed, and none is asked.
  env["DOCKER_HOST"] = "unix://" + (dir.path() / "no-docker.sock").string();
  for (const auto& [name, value] : overrides) env[name] = value;
  std::vector<std::string> argv = {
      "docker-compose", "--env-file", (dir.path() / "empty.env").string(), "-f",
      file.string(),    "config"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return RunTool(argv, env);
}

// Every scalar of a YAML text as PATH -> value (tests/deploy/yaml_flatten.py).
Flat FlattenYaml(const std::string& text) {
  TempDir dir;
  WriteText(dir.path() / "in.yaml", text);
  RunResult result = RunTool({kPython, (kSource / "tests/deploy/yaml_flatten.py").string(),
                              (dir.path() / "in.yaml").string()});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  Flat flat;
  std::stringstream lines(result.out);
  for (std::string line; std::getline(lines, line);) {
    const size_t tab = line.find('\t');
    if (tab != std::string::npos) flat[line.substr(0, tab)] = line.substr(tab + 1);
  }
  return flat;
}

// The entries of `flat` under `prefix` + '.', keyed by the rest of the path.
Flat Under(const Flat& flat, const std::string& prefix) {
  Flat part;
  const std::string start = prefix + ".";
  for (auto it = flat.lower_bound(start); it != flat.end() && it->first.rfind(start, 0) == 0;
       ++it) {
    part[it->first.substr(start.size())] = it->second;
  }
  return part;
}

// The list at `prefix`: prefix[0], prefix[1], ...
std::vector<std::string> ListAt(const Flat& flat, const std::string& prefix) {
  std::vector<std::string> items;
  for (int i = 0;; ++i) {
    auto it = flat.find(prefix + "[" + std::to_string(i) + "]");
    if (it == flat.end()) return items;
    items.push_back(it->second);
  }
}

// Compose's own file format escapes '$' as '$$'; the container sees one '$'.
std::string ComposeUnescape(std::string text) {
  for (size_t at = text.find("$$"); at != std::string::npos; at = text.find("$$", at + 1)) {
    text.erase(at, 1);
  }
  return text;
}

const fs::path kCompose = kSource / "deploy/docker-compose.yml";
const fs::path kK8s = kSource / "deploy/k8s";
const fs::path kDockerfile = kSource / "deploy/Dockerfile";
// CURVE is on in every deployment: the health check is a client with the status
// key, which the learner's list lets in.
constexpr char kKeysFolder[] = "/etc/taxirl/keys";
const std::vector<std::string> kHealthCommand = {"taxi",
                                                 "status",
                                                 "--connect",
                                                 "tcp://127.0.0.1:5555",
                                                 "--curve-key",
                                                 "/etc/taxirl/keys/status.key",
                                                 "--curve-server-key",
                                                 "/etc/taxirl/keys/learner.pub"};

// No plain bind to an address other machines reach (SPEC 6): a non-loopback TAXIRL_BIND
// comes with CURVE keys and without --insecure.
void ExpectCurveOnForNetworkBinds(const std::map<std::string, std::string>& variables,
                                  const std::string& where) {
  const auto value = [&](const std::string& name) {
    const auto found = variables.find(name);
    return found == variables.end() ? std::string() : found->second;
  };
  const std::string bind = value("TAXIRL_BIND");
  if (bind.rfind("tcp://127.", 0) == 0 || bind.rfind("ipc://", 0) == 0) return;
  EXPECT_FALSE(value("TAXIRL_CURVE_KEY").empty()) << where << ": plain bind to " << bind;
  EXPECT_FALSE(value("TAXIRL_CURVE_ALLOWED").empty()) << where << ": no allow-list";
  EXPECT_TRUE(value("TAXIRL_INSECURE").empty() || value("TAXIRL_INSECURE") == "false")
      << where << ": --insecure";
}

// ---------------------------------------------------------------------------------------
// docker-compose

TEST(ComposeFile, ConfigAcceptsTheFile) {
  ASSERT_TRUE(ToolInstalled("docker-compose", "docker-compose"));
  RunResult result = ComposeConfig(kCompose, {}, {"-q"});
  EXPECT_EQ(result.exit_code, 0) << result.both();
  result = ComposeConfig(kCompose, {}, {"--services"});
  EXPECT_EQ(result.out, "keys\nlearner\nworker\n") << result.both();
}

TEST(ComposeFile, ConfigRejectsBrokenCopies) {
  ASSERT_TRUE(ToolInstalled("docker-compose", "docker-compose"));
  const std::string good = ReadFile(kCompose);
  struct Broken {
    std::string from, to, complaint;
  };
  const std::vector<Broken> cases = {
      {"    environment:\n      # Workers find", "    enviroment:\n      # Workers find",
       "enviroment"},
      {"condition: service_healthy", "condition: service_happy", "service_happy"},
      {"      learner:\n        condition", "      learnr:\n        condition", "learnr"},
      {"      retries: 3", "      retires: 3", "retires"},
      {"\n  worker:\n", "\n worker:\n", "ParserError"},
  };
  TempDir dir;
  for (const Broken& broken : cases) {
    SCOPED_TRACE(broken.complaint);
    const fs::path copy = dir.path() / "docker-compose.yml";
    WriteText(copy, ReplaceOnce(good, broken.from, broken.to));
    RunResult result = ComposeConfig(copy, {}, {"-q"});
    EXPECT_NE(result.exit_code, 0) << "accepted a compose file with " << broken.complaint;
    EXPECT_NE(result.both().find(broken.complaint), std::string::npos) << result.both();
  }
  // A bad value from the shell is caught as well.
  RunResult result = ComposeConfig(kCompose, {{"TAXIRL_WORKERS", "two"}}, {"-q"});
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.both().find("\"two\" is not a valid integer"), std::string::npos)
      << result.both();
}

TEST(ComposeFile, WorkersFindAHealthyLearnerByServiceNameAndScale) {
  ASSERT_TRUE(ToolInstalled("docker-compose", "docker-compose"));
  ASSERT_TRUE(PythonModulesInstalled());
  RunResult config = ComposeConfig(kCompose, {{"TAXIRL_WORKERS", "3"}});
  ASSERT_EQ(config.exit_code, 0) << config.both();
  const Flat flat = FlattenYaml(config.out);
  const Flat learner = Under(flat, "0.services.learner");
  const Flat worker = Under(flat, "0.services.worker");

  // The learner listens on every interface of its container; workers reach it by name.
  ASSERT_EQ(learner.at("environment.TAXIRL_BIND"), "tcp://*:5555");
  EXPECT_EQ(worker.at("environment.TAXIRL_CONNECT"), "tcp://learner:5555");
  EXPECT_EQ(worker.at("depends_on.learner.condition"), "service_healthy");
  // The health check asks the learner over its own protocol.
  std::vector<std::string> test = ListAt(learner, "healthcheck.test");
  ASSERT_FALSE(test.empty());
  EXPECT_EQ(test.front(), "CMD");
  EXPECT_EQ(std::vector<std::string>(test.begin() + 1, test.end()), kHealthCommand);
  EXPECT_EQ(worker.at("healthcheck.test[0]"), "NONE") << "the image's check is for a learner";

  // CURVE on: the keys service fills a volume once, the learner waits for it, and every
  // key file the services name is in that volume, mounted read-only.
  const Flat keys = Under(flat, "0.services.keys");
  ASSERT_FALSE(keys.empty()) << "no one-shot keys service";
  const std::string key_script = keys.at("command[2]");
  for (const char* name : {"learner", "worker", "status"}) {
    EXPECT_NE(key_script.find(name), std::string::npos) << key_script;
  }
  EXPECT_NE(key_script.find("allowed.pub"), std::string::npos) << key_script;
  EXPECT_EQ(learner.at("depends_on.keys.condition"), "service_completed_successfully");
  std::map<std::string, std::string> learner_variables, worker_variables;
  for (const auto& [path, value] : Under(learner, "environment")) learner_variables[path] = value;
  for (const auto& [path, value] : Under(worker, "environment")) worker_variables[path] = value;
  ExpectCurveOnForNetworkBinds(learner_variables, "compose learner");
  for (const std::string& file :
       {learner.at("environment.TAXIRL_CURVE_KEY"), learner.at("environment.TAXIRL_CURVE_ALLOWED"),
        worker.at("environment.TAXIRL_CURVE_KEY"),
        worker.at("environment.TAXIRL_CURVE_SERVER_KEY")}) {
    EXPECT_EQ(fs::path(file).parent_path(), fs::path(kKeysFolder)) << file;
  }
  for (const Flat* service : {&learner, &worker}) {
    bool mounted = false;
    for (const std::string& mount : ListAt(*service, "volumes")) {
      mounted |= mount == std::string("taxirl-keys:") + kKeysFolder + ":ro";
    }
    EXPECT_TRUE(mounted) << "the keys volume is not mounted read-only";
  }

  // The checkpoint and the metrics live in a named volume, and a restart resumes.
  const std::string checkpoint = learner.at("environment.TAXIRL_CHECKPOINT");
  const std::string mount = learner.at("volumes[0]");
  const std::string volume = mount.substr(0, mount.find(':'));
  EXPECT_TRUE(flat.count("0.volumes." + volume + ".{}") || flat.count("0.volumes." + volume))
      << volume << " is not a named volume";
  const std::string target =
      mount.substr(mount.find(':') + 1, mount.rfind(':') - mount.find(':') - 1);
  EXPECT_EQ(fs::path(checkpoint).parent_path(), fs::path(target));
  EXPECT_EQ(learner.at("environment.TAXIRL_RESUME"), "true");
  EXPECT_EQ(learner.at("restart").rfind("on-failure", 0), 0u);
  EXPECT_EQ(worker.at("restart").rfind("on-failure", 0), 0u);

  // Scaling: the replica count comes from the shell, and nothing pins one container.
  EXPECT_EQ(worker.at("deploy.replicas"), "3");
  for (const auto& [path, value] : worker) {
    EXPECT_NE(path.rfind("container_name", 0), 0u) << "a fixed name forbids --scale";
    EXPECT_NE(path.rfind("ports", 0), 0u) << "a fixed host port forbids --scale";
    EXPECT_NE(path, "environment.TAXIRL_SEED") << "every replica would roll out the same games";
    EXPECT_NE(path, "environment.TAXIRL_ID") << "every replica would have the same id";
  }
}

// ---------------------------------------------------------------------------------------
// yamllint

TEST(Yamllint, AcceptsComposeAndManifests) {
  ASSERT_TRUE(ToolInstalled("yamllint", "yamllint"));
  RunResult result =
      RunTool({"yamllint", "--strict", "-c", (kSource / "deploy/.yamllint").string(),
               kCompose.string(), kK8s.string(), (kSource / "deploy/.yamllint").string()});
  EXPECT_EQ(result.exit_code, 0) << result.both();
}

TEST(Yamllint, RejectsBrokenCopies) {
  ASSERT_TRUE(ToolInstalled("yamllint", "yamllint"));
  const std::string good = ReadFile(kK8s / "learner.yaml");
  const std::vector<std::pair<std::string, std::string>> cases = {
      // A key given twice: most parsers silently keep the last one.
      {ReplaceOnce(good, "  replicas: 1\n", "  replicas: 1\n  replicas: 2\n"),
       "duplication of key"},
      {ReplaceOnce(good, "    type: Recreate\n", "    type: Recreate\n  \tpaused: true\n"),
       "syntax error"},
      {ReplaceOnce(good, "runAsNonRoot: true", "runAsNonRoot: yes"), "truthy"},
  };
  TempDir dir;
  for (const auto& [text, complaint] : cases) {
    SCOPED_TRACE(complaint);
    WriteText(dir.path() / "learner.yaml", text);
    RunResult result =
        RunTool({"yamllint", "--strict", "-c", (kSource / "deploy/.yamllint").string(),
                 (dir.path() / "learner.yaml").string()});
    EXPECT_EQ(result.exit_code, 1) << result.both();
    EXPECT_NE(result.both().find(complaint), std::string::npos) << result.both();
  }
}

// ---------------------------------------------------------------------------------------
// Kubernetes manifests

// The CURVE keys' Secret is made by `kubectl create secret` (README, Deploy), never kept in
// the repository: the one object pods may refer to that the manifests do not hold.
RunResult CheckManifests(const std::vector<std::string>& paths) {
  std::vector<std::string> argv = {kPython, (kSource / "tests/deploy/k8s_schema_check.py").string(),
                                   "--external", "Secret/taxirl-keys"};
  argv.insert(argv.end(), paths.begin(), paths.end());
  return RunTool(argv);
}

TEST(K8sManifests, CheckerAcceptsDeployK8s) {
  ASSERT_TRUE(PythonModulesInstalled());
  RunResult result = CheckManifests({kK8s.string()});
  EXPECT_EQ(result.exit_code, 0) << result.both();
  for (const char* object : {"Deployment/taxirl-learner: ok", "Deployment/taxirl-worker: ok",
                             "Service/learner: ok", "PersistentVolumeClaim/taxirl-runs: ok",
                             "ConfigMap/taxirl-learner-options: ok", "Kustomization/-: ok"}) {
    EXPECT_NE(result.out.find(object), std::string::npos) << object << "\n" << result.out;
  }
}

TEST(K8sManifests, CheckerRejectsBrokenManifests) {
  ASSERT_TRUE(PythonModulesInstalled());
  struct Broken {
    std::string file, from, to, complaint;
  };
  const std::vector<Broken> cases = {
      {"learner.yaml",
       "readinessProbe:", "readinesProbe:", ".readinesProbe: unknown field for V1Container"},
      {"worker.yaml", "  replicas: 2\n", "  replicas: two\n",
       ".spec.replicas: expected int, got str 'two'"},
      {"learner.yaml", "        - name: learner\n          image: taxirl",
       "        - image: taxirl", ".name: required field missing for V1Container"},
      {"learner.yaml", "containerPort: 5555", "containerPort: \"5555\"",
       ".containerPort: expected int, got str '5555'"},
      {"worker.yaml", "kind: Deployment", "kind: Deploymnt",
       "unknown apiVersion/kind apps/v1/Deploymnt"},
      {"learner.yaml", "claimName: taxirl-runs", "claimName: taxirl-run",
       "refers to PersistentVolumeClaim 'taxirl-run'"},
      {"options.yaml", "name: taxirl-worker-options", "name: taxirl-workers-options",
       "refers to ConfigMap 'taxirl-worker-options'"},
      {"worker.yaml", "secretName: taxirl-keys", "secretName: taxirl-key",
       "refers to Secret 'taxirl-key'"},
      {"learner.yaml", "  selector:\n    app.kubernetes.io/name: taxirl\n",
       "  selector:\n    app.kubernetes.io/name: taxi\n", "selects no pod template"},
      {"kustomization.yaml", "  - worker.yaml\n", "", "worker.yaml is not in its resources"},
  };
  for (const Broken& broken : cases) {
    SCOPED_TRACE(broken.complaint);
    TempDir dir;
    fs::copy(kK8s, dir.path());
    const fs::path file = dir.path() / broken.file;
    WriteText(file, ReplaceOnce(ReadFile(file), broken.from, broken.to));
    RunResult result = CheckManifests({dir.path().string()});
    EXPECT_EQ(result.exit_code, 1) << result.both();
    EXPECT_NE(result.out.find(broken.complaint), std::string::npos) << result.both();
  }
  // Not YAML at all, and a file that is not there.
  TempDir dir;
  WriteText(dir.path() / "bad.yaml", "kind: [unclosed\n");
  EXPECT_EQ(CheckManifests({(dir.path() / "bad.yaml").string()}).exit_code, 1);
  EXPECT_EQ(CheckManifests({(dir.path() / "missing.yaml").string()}).exit_code, 2);
}

TEST(K8sManifests, KustomizeRendersValidObjects) {
  ASSERT_TRUE(PythonModulesInstalled());
  // kubectl is not a Debian package the project can install (Debian's kubernetes-client
  // would clash with an installed kubectl); the raw files are checked above either way.
  if (!FindOnPath("kubectl")) GTEST_SKIP() << "kubectl is not installed";
  RunResult rendered = RunTool({"kubectl", "kustomize", kK8s.string()});
  ASSERT_EQ(rendered.exit_code, 0) << rendered.both();
  TempDir dir;
  WriteText(dir.path() / "rendered.yaml", rendered.out);
  RunResult result = CheckManifests({(dir.path() / "rendered.yaml").string()});
  EXPECT_EQ(result.exit_code, 0) << result.both();
  EXPECT_NE(result.out.find("8 passed, 0 failed"), std::string::npos) << result.out;
}

// The objects of deploy/k8s by kind/name, flattened.
std::map<std::string, Flat> K8sObjects() {
  std::map<std::string, Flat> objects;
  for (const char* file : {"learner.yaml", "worker.yaml", "options.yaml"}) {
    const Flat flat = FlattenYaml(ReadFile(kK8s / file));
    for (int doc = 0; flat.count(std::to_string(doc) + ".kind"); ++doc) {
      const std::string prefix = std::to_string(doc);
      objects[flat.at(prefix + ".kind") + "/" + flat.at(prefix + ".metadata.name")] =
          Under(flat, prefix);
    }
  }
  return objects;
}

TEST(K8sManifests, OneLearnerWithProbesAClaimAndLimitsAndWorkersThatFindIt) {
  ASSERT_TRUE(PythonModulesInstalled());
  std::map<std::string, Flat> objects = K8sObjects();
  ASSERT_TRUE(objects.count("Deployment/taxirl-learner"));
  ASSERT_TRUE(objects.count("Deployment/taxirl-worker"));
  ASSERT_TRUE(objects.count("Service/learner"));
  const Flat& learner = objects["Deployment/taxirl-learner"];
  const Flat& worker = objects["Deployment/taxirl-worker"];
  const Flat& options = objects["ConfigMap/taxirl-learner-options"];
  const Flat& worker_options = objects["ConfigMap/taxirl-worker-options"];

  // One global model: one replica, never two side by side.
  EXPECT_EQ(learner.at("spec.replicas"), "1");
  EXPECT_EQ(learner.at("spec.strategy.type"), "Recreate");
  const std::string c = "spec.template.spec.containers[0].";
  EXPECT_EQ(ListAt(learner, c + "readinessProbe.exec.command"), kHealthCommand);
  EXPECT_EQ(ListAt(learner, c + "livenessProbe.exec.command"), kHealthCommand);
  // The checkpoint is on the claim.
  EXPECT_EQ(learner.at("spec.template.spec.volumes[0].persistentVolumeClaim.claimName"),
            "taxirl-runs");
  EXPECT_EQ(fs::path(options.at("data.TAXIRL_CHECKPOINT")).parent_path(),
            fs::path(learner.at(c + "volumeMounts[0].mountPath")));
  EXPECT_EQ(options.at("data.TAXIRL_RESUME"), "true");
  for (const Flat* pod : {&learner, &worker}) {
    for (const char* resource : {"resources.requests.cpu", "resources.requests.memory",
                                 "resources.limits.cpu", "resources.limits.memory"}) {
      EXPECT_TRUE(pod->count(c + resource)) << resource;
    }
    EXPECT_EQ(pod->at("spec.template.spec.securityContext.runAsNonRoot"), "true");
  }
  // Workers reach the Service by name on its port.
  const Flat& service = objects["Service/learner"];
  EXPECT_EQ(worker_options.at("data.TAXIRL_CONNECT"),
            "tcp://learner:" + service.at("spec.ports[0].port"));
  EXPECT_EQ(options.at("data.TAXIRL_BIND"), "tcp://*:" + learner.at(c + "ports[0].containerPort"));
  EXPECT_FALSE(worker_options.count("data.TAXIRL_SEED"));
  EXPECT_FALSE(worker_options.count("data.TAXIRL_ID"));

  // CURVE on: both pods mount the keys Secret read-only where the options point.
  std::map<std::string, std::string> variables;
  for (const auto& [path, value] : Under(options, "data")) variables[path] = value;
  ExpectCurveOnForNetworkBinds(variables, "k8s learner");
  for (const std::string& file :
       {options.at("data.TAXIRL_CURVE_KEY"), options.at("data.TAXIRL_CURVE_ALLOWED"),
        worker_options.at("data.TAXIRL_CURVE_KEY"),
        worker_options.at("data.TAXIRL_CURVE_SERVER_KEY")}) {
    EXPECT_EQ(fs::path(file).parent_path(), fs::path(kKeysFolder)) << file;
  }
  for (const Flat* pod : {&learner, &worker}) {
    std::string volume;
    for (int i = 0; pod->count(c + "volumeMounts[" + std::to_string(i) + "].mountPath"); ++i) {
      const std::string mount = c + "volumeMounts[" + std::to_string(i) + "].";
      if (pod->at(mount + "mountPath") != kKeysFolder) continue;
      EXPECT_EQ(pod->at(mount + "readOnly"), "true");
      volume = pod->at(mount + "name");
    }
    ASSERT_FALSE(volume.empty()) << "the keys are not mounted at " << kKeysFolder;
    bool from_secret = false;
    const std::string v = "spec.template.spec.volumes[";
    for (int i = 0; pod->count(v + std::to_string(i) + "].name"); ++i) {
      if (pod->at(v + std::to_string(i) + "].name") != volume) continue;
      from_secret = pod->count(v + std::to_string(i) + "].secret.secretName") &&
                    pod->at(v + std::to_string(i) + "].secret.secretName") == "taxirl-keys";
    }
    EXPECT_TRUE(from_secret) << "the keys volume is not the taxirl-keys Secret";
  }
}

// ---------------------------------------------------------------------------------------
// Dockerfile

struct Instruction {
  std::string keyword;  // upper case
  std::string args;
  int stage = -1;  // index of the FROM it follows; -1 before the first
};

// Parses a Dockerfile: comments dropped, continuation lines joined.
std::vector<Instruction> ParseDockerfile(const std::string& text) {
  std::vector<Instruction> instructions;
  std::stringstream lines(text);
  std::string logical;
  int stage = -1;
  for (std::string line; std::getline(lines, line);) {
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    line = line.substr(first);
    const bool continues = !line.empty() && line.back() == '\\';
    if (continues) line.pop_back();
    logical += (logical.empty() ? "" : " ") + line;
    if (continues) continue;
    Instruction instruction;
    const size_t space = logical.find(' ');
    instruction.keyword = logical.substr(0, space);
    for (char& ch : instruction.keyword) ch = static_cast<char>(std::toupper(ch));
    instruction.args = space == std::string::npos ? "" : logical.substr(space + 1);
    if (instruction.keyword == "FROM") ++stage;
    instruction.stage = stage;
    instructions.push_back(instruction);
    logical.clear();
  }
  return instructions;
}

// The words of `text` (whitespace, quotes, commas and brackets are separators).
std::vector<std::string> Words(const std::string& text) {
  std::vector<std::string> words;
  std::string word;
  for (char ch : text + " ") {
    if (std::isspace(static_cast<unsigned char>(ch)) || ch == '"' || ch == ',' || ch == '[' ||
        ch == ']') {
      if (!word.empty()) words.push_back(word);
      word.clear();
    } else {
      word += ch;
    }
  }
  return words;
}

bool Contains(const std::vector<std::string>& words, const std::vector<std::string>& run) {
  return std::search(words.begin(), words.end(), run.begin(), run.end()) != words.end();
}

// The packages of every `apt-get install` in `stage`.
std::set<std::string> AptPackages(const std::vector<Instruction>& instructions, int stage) {
  std::set<std::string> packages;
  for (const Instruction& instruction : instructions) {
    if (instruction.stage != stage || instruction.keyword != "RUN") continue;
    const std::vector<std::string> words = Words(instruction.args);
    for (size_t i = 0; i + 1 < words.size(); ++i) {
      if (words[i] != "install" || i == 0 || words[i - 1] != "apt-get") continue;
      for (size_t j = i + 1; j < words.size() && words[j] != "&&"; ++j) {
        if (words[j][0] != '-') packages.insert(words[j]);
      }
    }
  }
  return packages;
}

TEST(Dockerfile, TwoStagesOnABaseImageArgumentAndANonRootRuntime) {
  const std::string text = ReadFile(kDockerfile);
  // BuildKit would fetch a "# syntax=" frontend from a registry.
  EXPECT_FALSE(std::regex_search(
      text, std::regex(R"(^#\s*syntax\s*=)", std::regex::icase | std::regex::multiline)));
  const std::vector<Instruction> instructions = ParseDockerfile(text);
  ASSERT_FALSE(instructions.empty());
  EXPECT_EQ(instructions[0].keyword, "ARG");
  EXPECT_EQ(instructions[0].args, "BASE_IMAGE=debian:bookworm-slim");
  std::vector<std::string> stages;
  for (const Instruction& instruction : instructions) {
    if (instruction.keyword != "FROM") continue;
    std::vector<std::string> words = Words(instruction.args);
    ASSERT_EQ(words.size(), 3u) << instruction.args;
    EXPECT_EQ(words[0], "${BASE_IMAGE}");
    EXPECT_EQ(words[1], "AS");
    stages.push_back(words[2]);
  }
  ASSERT_EQ(stages, (std::vector<std::string>{"build", "runtime"}));

  bool installs_deps = false, native_arg = false, release = false, three_targets = false;
  for (const Instruction& i : instructions) {
    if (i.stage != 0) continue;
    const std::vector<std::string> words = Words(i.args);
    installs_deps |= i.keyword == "RUN" &&
                     Contains(words, {"TAXIRL_DEPS=build", "bash", "/src/deploy/install-deps.sh"});
    native_arg |= i.keyword == "ARG" && i.args == "TAXIRL_NATIVE=OFF";
    release |= i.keyword == "RUN" && Contains(words, {"-DCMAKE_BUILD_TYPE=Release"}) &&
               Contains(words, {"-DTAXIRL_NATIVE=${TAXIRL_NATIVE}"});
    three_targets |= Contains(words, {"--target", "taxi", "taxi-learner", "taxi-worker"});
  }
  EXPECT_TRUE(installs_deps) << "the build stage installs through deploy/install-deps.sh";
  EXPECT_TRUE(native_arg) << "ARG TAXIRL_NATIVE=OFF in the build stage";
  EXPECT_TRUE(release) << "a Release build with -DTAXIRL_NATIVE=${TAXIRL_NATIVE}";
  EXPECT_TRUE(three_targets);

  std::string user, healthcheck, cmd;
  std::vector<std::string> copied;
  for (const Instruction& i : instructions) {
    if (i.stage != 1) continue;
    if (i.keyword == "USER") user = i.args;
    if (i.keyword == "HEALTHCHECK") healthcheck = i.args;
    if (i.keyword == "CMD") cmd = i.args;
    if (i.keyword == "COPY") {
      std::vector<std::string> words = Words(i.args);
      ASSERT_FALSE(words.empty());
      EXPECT_EQ(words[0], "--from=build") << "the runtime stage takes only build outputs";
      copied.assign(words.begin() + 1, words.end() - 1);
    }
    if (i.keyword == "RUN") {
      EXPECT_EQ(i.args.find("install-deps.sh"), std::string::npos) << "no build tools at run time";
    }
  }
  EXPECT_EQ(copied, (std::vector<std::string>{"/build/deploy/taxi", "/build/learner/taxi-learner",
                                              "/build/worker/taxi-worker"}));
  const std::string user_name = user.substr(0, user.find(':'));
  EXPECT_FALSE(user_name.empty()) << "the runtime stage sets USER";
  EXPECT_NE(user_name, "root");
  EXPECT_NE(user_name, "0");
  EXPECT_NE(text.find("useradd --system --uid 10001 --gid taxirl"), std::string::npos);
  EXPECT_EQ(user_name, "taxirl");
  EXPECT_TRUE(Contains(Words(healthcheck), {"CMD"}));
  EXPECT_TRUE(Contains(Words(healthcheck), kHealthCommand)) << healthcheck;
  EXPECT_EQ(Words(cmd).front(), "taxi-learner");

  for (const std::string& package : AptPackages(instructions, 1)) {
    EXPECT_EQ(package.find("-dev"), std::string::npos) << package << " at run time";
  }
}

const fs::path kLearner = kBinary / "learner/taxi-learner";
const fs::path kWorker = kBinary / "worker/taxi-worker";
const fs::path kTaxi = kBinary / "deploy/taxi";

// Success when taxi-learner, taxi-worker and taxi are built; else a failure naming the first
// that is not.
::testing::AssertionResult ServiceProgramsBuilt() {
  for (const fs::path& program : {kLearner, kWorker, kTaxi}) {
    if (!fs::exists(program)) return ::testing::AssertionFailure() << program << " is not built";
  }
  return ::testing::AssertionSuccess();
}

TEST(Dockerfile, RuntimeStageInstallsEveryLibraryTheProgramsLink) {
  ASSERT_TRUE(ServiceProgramsBuilt());
  ASSERT_TRUE(ToolInstalled("readelf", "binutils"));
  const std::set<std::string> installed = AptPackages(ParseDockerfile(ReadFile(kDockerfile)), 1);
  // In every Debian base image (minbase): C, C++ and GCC runtime.
  const std::set<std::string> in_base = {"libc6", "libstdc++6", "libgcc-s1"};
  for (const fs::path& program : {kLearner, kWorker, kTaxi}) {
    SCOPED_TRACE(program.string());
    RunResult ldd = RunTool({"ldd", program.string()});
    ASSERT_EQ(ldd.exit_code, 0) << ldd.both();
    RunResult dynamic = RunTool({"readelf", "-d", program.string()});
    ASSERT_EQ(dynamic.exit_code, 0) << dynamic.both();
    std::regex needed_line(R"(\(NEEDED\)\s+Shared library: \[([^\]]+)\])");
    for (std::sregex_iterator it(dynamic.out.begin(), dynamic.out.end(), needed_line), end;
         it != end; ++it) {
      const std::string library = (*it)[1];
      const size_t line = ldd.out.find("\t" + library + " => ");
      ASSERT_NE(line, std::string::npos) << library << " not found by ldd:\n" << ldd.out;
      const size_t start = line + library.size() + 5;
      const std::string path = ldd.out.substr(start, ldd.out.find(' ', start) - start);
      // dpkg knows each file by the path its package installs: /lib or /usr/lib (merged).
      const std::string real = fs::canonical(path).string();
      RunResult owner;
      for (const std::string& candidate :
           {path, real, real.rfind("/usr/", 0) == 0 ? real.substr(4) : "/usr" + real}) {
        owner = RunTool({"dpkg", "-S", candidate});
        if (owner.exit_code == 0) break;
      }
      ASSERT_EQ(owner.exit_code, 0) << "no Debian package owns " << path;
      const std::string package = owner.out.substr(0, owner.out.find_first_of(":,"));
      if (in_base.count(package)) continue;
      // A sanitizer build (the asan-ubsan and tsan presets) links the sanitizer's runtime;
      // the image is built from a release build, which does not.
      if (std::regex_match(package, std::regex("lib(a|ub|t|l)san[0-9]+"))) continue;
      EXPECT_TRUE(installed.count(package))
          << library << " comes from " << package << ", which the runtime stage does not install";
    }
  }
}

// ---------------------------------------------------------------------------------------
// The compose topology as plain processes

// One compose service as a plain process: its command and its environment.
struct ServiceProcess {
  std::vector<std::string> command;
  Environment environment;
};

ServiceProcess FromCompose(const Flat& config, const std::string& service) {
  const Flat part = Under(config, "0.services." + service);
  ServiceProcess process;
  for (const std::string& arg : ListAt(part, "command")) {
    process.command.push_back(ComposeUnescape(arg));
  }
  for (const auto& [path, value] : Under(part, "environment")) {
    process.environment[path] = ComposeUnescape(value);
  }
  return process;
}

// The variables the container test sets (deploy/container-test.sh): the classic game, a
// fixed seed, the JSON report.
const Environment kRunOverrides = {
    {"TAXIRL_GAME", "classic"}, {"TAXIRL_SEED", "7"}, {"TAXIRL_JSON", "true"}};

Flat ComposeRunConfig() {
  RunResult config = ComposeConfig(kCompose, kRunOverrides);
  EXPECT_EQ(config.exit_code, 0) << config.both();
  return FlattenYaml(config.out);
}

// `--name` appears in a program's --help as an option.
bool HelpHasOption(const std::string& help, const std::string& name) {
  return std::regex_search(help, std::regex("(^|[\\s,])--" + name + "([\\s=,]|$)"));
}

std::string OptionOf(const std::string& variable) {  // TAXIRL_MAX_STEPS -> max-steps
  std::string option = variable.substr(7);
  for (char& ch : option) ch = ch == '_' ? '-' : static_cast<char>(std::tolower(ch));
  return option;
}

TEST(ComposeTopology, EveryComposeVariableIsAnOptionAndEveryOptionAVariable) {
  ASSERT_TRUE(ToolInstalled("docker-compose", "docker-compose"));
  ASSERT_TRUE(PythonModulesInstalled());
  ASSERT_TRUE(ServiceProgramsBuilt());
  const Flat config = ComposeRunConfig();
  // Options a compose service must not set for all replicas or that mean nothing there.
  const std::map<std::string, std::set<std::string>> not_in_compose = {
      // --force would overwrite the volume's checkpoint at every restart.
      {"learner", {"help", "config", "print-config", "workers", "force"}},
      {"worker", {"help", "config", "print-config", "id", "seed"}}};
  for (const auto& [service, program] :
       {std::pair<std::string, fs::path>{"learner", kLearner}, {"worker", kWorker}}) {
    SCOPED_TRACE(service);
    RunResult help = RunTool({program.string(), "--help"});
    ASSERT_EQ(help.exit_code, 0) << help.both();
    const ServiceProcess process = FromCompose(config, service);
    for (const auto& [variable, value] : process.environment) {
      if (variable.rfind("TAXIRL_", 0) != 0) continue;
      EXPECT_TRUE(HelpHasOption(help.out, OptionOf(variable)))
          << variable << " is set by the compose file but " << program.filename() << " has no --"
          << OptionOf(variable);
    }
    std::regex option_line(R"((?:^|\n)\s+(?:-\w,)?--([a-z0-9-]+))");
    for (std::sregex_iterator it(help.out.begin(), help.out.end(), option_line), end; it != end;
         ++it) {
      const std::string option = (*it)[1];
      if (not_in_compose.at(service).count(option)) continue;
      std::string variable = "TAXIRL_";
      for (char ch : option) variable += ch == '-' ? '_' : static_cast<char>(std::toupper(ch));
      EXPECT_TRUE(process.environment.count(variable))
          << "--" << option << " of " << program.filename()
          << " cannot be set through the compose file (" << variable << ")";
    }
  }
}

// The build folders first on PATH: the programs a container has in /usr/local/bin.
Environment WithProgramsOnPath(Environment env) {
  env["PATH"] = (kBinary / "learner").string() + ":" + (kBinary / "worker").string() + ":" +
                (kBinary / "deploy").string() + ":" + env["PATH"];
  return env;
}

// Runs a compose service's command with its environment, the build folders on PATH.
std::unique_ptr<BackgroundProcess> StartService(const ServiceProcess& process, const fs::path& logs,
                                                const std::string& name) {
  Environment env = CleanEnvironment();
  for (const auto& [variable, value] : process.environment) env[variable] = value;
  env = WithProgramsOnPath(env);
  return StartChild(process.command, env, logs / (name + ".out"), logs / (name + ".err"));
}

// `text` with every `from` replaced by `to`.
std::string ReplaceAll(std::string text, const std::string& from, const std::string& to) {
  for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}

// The compose services as plain processes, with what only a container has replaced: its
// own network namespace and the volumes. The keys service's own script makes the CURVE
// keys into `dir`/keys instead of the keys volume; the learner binds loopback on a port of
// its choosing (port 0, read back from its log) instead of *:5555, the workers connect
// there instead of learner:5555, and the checkpoint goes to `dir` instead of the volume.
struct Topology {
  ServiceProcess learner;
  ServiceProcess worker;
  int replicas = 0;
  fs::path checkpoint;
};

Topology PlainProcessTopology(const fs::path& dir) {
  const Flat config = ComposeRunConfig();
  Topology topology;
  topology.learner = FromCompose(config, "learner");
  topology.worker = FromCompose(config, "worker");
  topology.replicas = std::stoi(config.at("0.services.worker.deploy.replicas"));

  const fs::path keys = dir / "keys";
  fs::create_directories(keys);
  ServiceProcess key_service = FromCompose(config, "keys");
  for (std::string& arg : key_service.command) arg = ReplaceAll(arg, kKeysFolder, keys.string());
  const RunResult made = RunTool(key_service.command, WithProgramsOnPath(CleanEnvironment()));
  EXPECT_EQ(made.exit_code, 0) << made.both();
  for (ServiceProcess* process : {&topology.learner, &topology.worker}) {
    for (auto& [variable, value] : process->environment) {
      value = ReplaceAll(value, kKeysFolder, keys.string());
    }
  }

  Environment& learner_env = topology.learner.environment;
  EXPECT_EQ(learner_env["TAXIRL_BIND"], "tcp://*:5555");
  EXPECT_EQ(topology.worker.environment["TAXIRL_CONNECT"], "tcp://learner:5555");
  learner_env["TAXIRL_BIND"] = "tcp://127.0.0.1:*";
  topology.checkpoint = dir / fs::path(learner_env["TAXIRL_CHECKPOINT"]).filename();
  learner_env["TAXIRL_CHECKPOINT"] = topology.checkpoint.string();
  learner_env["TAXIRL_RUN_DIR"] =
      (dir / fs::path(learner_env["TAXIRL_RUN_DIR"]).filename()).string();
  return topology;
}

// The endpoint a learner started on port 0 logs once it listens, or "" at the deadline.
std::string WaitForEndpoint(const BackgroundProcess& learner, Clock::time_point deadline) {
  const std::regex listening(R"(listening on (tcp://127\.0\.0\.1:\d+))");
  while (Clock::now() < deadline) {
    std::smatch match;
    const std::string log = learner.Stderr();
    if (std::regex_search(log, match, listening)) return match[1];
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling the log file
  }
  return "";
}

// Runs the learner and `workers` workers until the learner exits; returns its report.
std::string TrainToTheEnd(const Topology& topology, int workers, const fs::path& dir,
                          const std::string& name, std::string* learner_log = nullptr) {
  std::unique_ptr<BackgroundProcess> learner =
      StartService(topology.learner, dir, name + "-learner");
  const std::string endpoint = WaitForEndpoint(*learner, Clock::now() + std::chrono::seconds(30));
  EXPECT_FALSE(endpoint.empty()) << "the learner did not say where it listens:\n"
                                 << learner->Stderr();
  ServiceProcess worker = topology.worker;
  worker.environment["TAXIRL_CONNECT"] = endpoint;
  std::vector<std::unique_ptr<BackgroundProcess>> worker_processes;
  for (int i = 0; i < workers && !endpoint.empty(); ++i) {
    worker_processes.push_back(StartService(worker, dir, name + "-worker" + std::to_string(i)));
  }
  std::optional<int> learner_exit = ExitCode(*learner, kTrainingTimeout);
  if (learner_log) *learner_log = learner->Stderr();
  EXPECT_TRUE(learner_exit.has_value()) << "the learner did not finish in time:\n"
                                        << learner->Stderr();
  EXPECT_EQ(learner_exit.value_or(-1), 0) << learner->Stderr();

  // Workers leave by themselves once the learner says training is over, each with its own
  // seed (the effective options each prints at start).
  std::set<std::string> seeds;
  for (auto& worker_process : worker_processes) {
    std::optional<int> worker_exit = ExitCode(*worker_process, std::chrono::seconds(30));
    EXPECT_TRUE(worker_exit.has_value()) << "a worker did not stop:\n" << worker_process->Stderr();
    EXPECT_EQ(worker_exit.value_or(-1), 0) << worker_process->Stderr();
    std::smatch seed;
    const std::string log = worker_process->Stderr();
    if (std::regex_search(log, seed, std::regex(R"(\bseed=(\d+))"))) seeds.insert(seed[1]);
  }
  EXPECT_EQ(seeds.size(), worker_processes.size())
      << "every worker should show its seed, all different";
  return learner->Stdout();
}

TEST(ComposeTopology, LearnerAndTwoWorkersTrainAsPlainProcessesWithTheComposeEnvironment) {
  ASSERT_TRUE(ToolInstalled("docker-compose", "docker-compose"));
  ASSERT_TRUE(PythonModulesInstalled());
  ASSERT_TRUE(ServiceProgramsBuilt());
  TempDir dir;
  const Topology topology = PlainProcessTopology(dir.path());
  ASSERT_EQ(topology.replicas, 2);
  const std::string report = TrainToTheEnd(topology, topology.replicas, dir.path(), "run");
  EXPECT_TRUE(std::regex_search(report, std::regex(R"("solved":true)"))) << report;
  EXPECT_TRUE(std::regex_search(report, std::regex(R"("game":"classic")"))) << report;
  EXPECT_TRUE(std::regex_search(report, std::regex(R"("seed":7\b)"))) << report;
  EXPECT_TRUE(std::regex_search(report, std::regex(R"("workers":2\b)"))) << report;
}

// The version in a JSON report, or -1.
long long ReportVersion(const std::string& report) {
  std::smatch version;
  return std::regex_search(report, version, std::regex(R"("version":(\d+))"))
             ? std::stoll(version[1])
             : -1;
}

TEST(ComposeTopology, RestartedLearnerResumesFromTheCheckpointInTheVolume) {
  ASSERT_TRUE(ToolInstalled("docker-compose", "docker-compose"));
  ASSERT_TRUE(PythonModulesInstalled());
  ASSERT_TRUE(ServiceProgramsBuilt());
  TempDir dir;
  const Topology topology = PlainProcessTopology(dir.path());
  const std::string first = TrainToTheEnd(topology, topology.replicas, dir.path(), "first");
  ASSERT_TRUE(fs::exists(topology.checkpoint)) << "no checkpoint where the volume would be";
  const long long first_version = ReportVersion(first);
  ASSERT_GT(first_version, 0) << first;

  // The same container started again (same environment, same volume), as after a crash. With
  // one worker: the resumed run is solved at its first check, a few milliseconds after the
  // first push, so a second worker could come after the end and, never told to stop, keep
  // retrying as it would for a restarting learner (CI saw it once under load).
  std::string log;
  const std::string second = TrainToTheEnd(topology, 1, dir.path(), "second", &log);
  EXPECT_TRUE(std::regex_search(second, std::regex(R"("solved":true)"))) << second;
  EXPECT_GT(ReportVersion(second), first_version) << "it started over instead of resuming";
  // Its first progress line already has the first run's version.
  std::smatch progress;
  ASSERT_TRUE(std::regex_search(log, progress, std::regex(R"(version (\d+) \|)"))) << log;
  EXPECT_GE(std::stoll(progress[1]), first_version) << log;
}

TEST(ComposeTopology, BadVariableStopsTheServiceWithExit2AndSaysWhatItAccepts) {
  ASSERT_TRUE(ToolInstalled("docker-compose", "docker-compose"));
  ASSERT_TRUE(PythonModulesInstalled());
  ASSERT_TRUE(ServiceProgramsBuilt());
  Environment bad = kRunOverrides;
  bad["TAXIRL_GAME"] = "chess";
  RunResult config = ComposeConfig(kCompose, bad);
  ASSERT_EQ(config.exit_code, 0) << "compose passes the value on; the learner judges it";
  const Flat flat = FlattenYaml(config.out);
  ServiceProcess learner = FromCompose(flat, "learner");
  learner.environment["TAXIRL_BIND"] = "tcp://127.0.0.1:*";
  TempDir dir;
  learner.environment["TAXIRL_CHECKPOINT"] = (dir.path() / "learner.ckpt").string();
  std::unique_ptr<BackgroundProcess> process = StartService(learner, dir.path(), "learner");
  std::optional<int> exit_code = ExitCode(*process, std::chrono::seconds(30));
  ASSERT_TRUE(exit_code.has_value());
  EXPECT_EQ(*exit_code, 2);
  const std::string message = process->Stderr();
  EXPECT_NE(message.find("TAXIRL_GAME"), std::string::npos) << "names the variable: " << message;
  EXPECT_NE(message.find("chess"), std::string::npos) << message;
  EXPECT_NE(message.find("classic"), std::string::npos) << "what it accepts: " << message;

  ServiceProcess worker = FromCompose(flat, "worker");
  worker.environment["TAXIRL_GIVE_UP_AFTER"] = "-1";
  process = StartService(worker, dir.path(), "worker");
  exit_code = ExitCode(*process, std::chrono::seconds(30));
  ASSERT_TRUE(exit_code.has_value());
  EXPECT_EQ(*exit_code, 2);
  EXPECT_NE(process->Stderr().find("TAXIRL_GIVE_UP_AFTER"), std::string::npos) << process->Stderr();
}

}  // namespace
