// The run folder (SPEC 7): every `taxi train` and `taxi-learner` run writes one,
// by default runs/<algorithm>-<game>-seed<S>-<UTC time>/, holding
//   config          the effective options, in the format `--config` reads;
//   checkpoint      the model (unless --checkpoint names another file);
//   metrics.jsonl   a header line, then one line per exact check;
//   report.json     the final report, the JSON of `--json`.
// Reentrant functions over paths; nothing here holds state.
#pragma once

#include <chrono>
#include <string>
#include <string_view>

#include "common/base/status.h"
#include "common/files/file_system.h"
#include "common/training/train_options.h"

namespace taxirl {

struct RunPaths {
  std::string dir;
  std::string config() const { return dir + "/config"; }
  std::string checkpoint() const { return dir + "/checkpoint"; }
  std::string metrics() const { return dir + "/metrics.jsonl"; }
  std::string report() const { return dir + "/report.json"; }
};

// "runs/a3c-three-seed1-20261216T080102Z" for a run started at `start`.
std::string DefaultRunDir(const TrainOptions& options, std::chrono::system_clock::time_point start);

// Makes `dir` (and its parents). With `fresh`, a folder that already exists is not reused:
// "-2", "-3", ... is appended until the name is new (two runs started in one second).
// Returns the folder made.
enum class RunDirUse { kFresh, kExisting };
Result<std::string> MakeRunDir(const std::string& dir, RunDirUse use);

// The options of `effective` (cli::EffectiveOptions' text) that describe the training,
// without those that name this run's folder or output (run-dir, resume, json, quiet,
// print-config, config): what <run>/config holds, so that `--config <run>/config` repeats
// the run instead of writing into it.
std::string RunConfigText(std::string_view effective);

// Writes `text` to `path` whole and durably through `file_system` (WriteFileAtomically: a
// unique temporary file, fsync, rename, folder fsync): a reader, or the file after a crash,
// holds the old text or the new, never a part.
Status WriteTextFile(const std::string& path, std::string_view text,
                     FileSystem& file_system = PosixFileSystem());

// "2026-12-16T08:01:02Z", and the same as a folder name's part: "20261216T080102Z".
std::string UtcTimestamp(std::chrono::system_clock::time_point time);
std::string UtcFolderTime(std::chrono::system_clock::time_point time);

}  // namespace taxirl
