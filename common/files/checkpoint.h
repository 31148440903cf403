// Checkpoint files: the saved state of a training run (SPEC 5-6).
//
// A checkpoint holds the config (game, gamma, seed, algorithm, masking, the effective
// training options), the network shape, the flat weights, the optimiser state, the weight
// version, the run's counters and the states of its random streams: enough to score the
// policy (`taxi eval`), watch it (`taxi watch`) or resume training bit for bit.
//
// The file is a 24-byte header (magic "TAXIRLCK", format version, CRC-32C of the payload,
// payload length) followed by one serialized taxirl.checkpoint.Checkpoint
// (proto/checkpoint.proto). SaveCheckpoint writes it atomically; LoadCheckpoint checks
// every byte and every invariant before it hands anything back.
//
// Thread safety: the functions are reentrant; concurrent saves to one path leave one
// complete file (the last rename wins), never a mixture.
//
// The code is split by concept: common/base/crc32c.cc the checksum, common/files/checkpoint.cc the
// struct <-> proto codec and the header, common/files/checkpoint_file.cc the files, through the
// FileSystem seam (common/files/file_system.h) so tests inject failed writes and full disks.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "common/base/random.h"
#include "common/base/status.h"
#include "common/files/file_system.h"
#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"
#include "common/net/optimizer.h"
#include "common/training/train_options.h"

namespace taxirl {

// The header layout; see proto/checkpoint.proto.
inline constexpr char kCheckpointMagic[8] = {'T', 'A', 'X', 'I', 'R', 'L', 'C', 'K'};
// Bumped by any change old readers would misread, including a change of the flat parameter
// layout of common/net/actor_critic_net.h: the same shape with another layout has the same
// size, so only this number tells the two apart.
inline constexpr uint32_t kCheckpointFormatVersion = 1;
inline constexpr size_t kCheckpointHeaderSize = 24;
// No checkpoint file is larger: protobuf parses at most 2 GiB, and the largest network
// (8 layers of 4096) with Adam's two state vectors stays below it. A bigger file (or a
// device, a FIFO, a directory) is refused before a byte is read.
inline constexpr uint64_t kMaxCheckpointBytes = uint64_t{2} << 30;

// The run's counters at the moment of the checkpoint (the parameter server's, plus the
// wall time).
struct CheckpointCounters {
  int64_t env_steps = 0;
  int64_t episodes = 0;
  int64_t updates = 0;
  int64_t rejected_stale = 0;       // gradients rejected as too stale (SPEC 6)
  int64_t rejected_invalid = 0;     // gradients rejected as of the wrong size or not finite
  double episode_return_sum = 0.0;  // returns of the episodes counted, in game rewards
  double seconds = 0.0;             // wall time trained so far

  bool operator==(const CheckpointCounters&) const = default;
};

// An optimiser's state as Optimizer::state() and Optimizer::steps() give it: one vector
// per Optimizer::StateVectors(kind), each as long as the weights.
struct OptimizerSnapshot {
  OptimizerKind kind = OptimizerKind::kRmsProp;
  int64_t steps = 0;
  std::vector<Eigen::VectorXf> state;
};

struct Checkpoint {
  // --- The config ---
  Algorithm algorithm = Algorithm::kA3c;
  GameConfig game;  // the exact score is computed on this game
  double gamma = 0.99;
  uint64_t seed = 0;
  Masking masking = Masking::kOn;  // the policy's mask, in acting and in scoring
  // The effective training options, `option -> value` as `taxi train` prints them at
  // start. Informational: nothing above is read from here.
  std::map<std::string, std::string> options;

  // --- The model ---
  NetworkShape shape;       // shape.game == game.game
  Eigen::VectorXf weights;  // shape.num_parameters() floats, all finite
  OptimizerSnapshot optimizer;
  int64_t weight_version = 0;  // updates applied to the weights, >= 0

  // --- Where the run is ---
  CheckpointCounters counters;
  std::vector<NamedRngState> rng_states;
};

// Builds the checkpoint of a training run in one call: the config, masking and the options
// map from `options`, the shape from options.network_shape(), the optimiser kind from
// options.optimizer, and the state as given: the weights, Optimizer::state() and
// Optimizer::steps() (ParameterServer::SaveState() holds all of them), the weight version,
// the counters and the random streams. Nothing is checked here; SaveCheckpoint checks.
Checkpoint MakeCheckpoint(const TrainOptions& options, Eigen::VectorXf weights,
                          std::vector<Eigen::VectorXf> optimizer_state, int64_t optimizer_steps,
                          int64_t weight_version, const CheckpointCounters& counters,
                          std::vector<NamedRngState> rng_states = {});

// Writes `checkpoint` to `path` atomically: a temporary file in the same folder, fsync,
// rename over `path`, fsync of the folder. On failure `path` is left as it was (the old
// checkpoint, or nothing) and the temporary file is removed. InvalidArgument if the
// checkpoint breaks an invariant of the struct above; IoError if the system says no.
Status SaveCheckpoint(const Checkpoint& checkpoint, const std::string& path,
                      FileSystem& file_system = PosixFileSystem());

// What a caller requires of a checkpoint besides its own consistency, e.g. a learner
// resuming a run with the same game and network.
struct CheckpointExpectations {
  std::optional<GameConfig> game = std::nullopt;     // every field must match
  std::optional<NetworkShape> shape = std::nullopt;  // must match exactly
};

// Reads and checks `path`. Fails, with a message that names the path and what was wrong,
// on a missing or unreadable file (IoError); a directory, a device, a FIFO or a file over
// kMaxCheckpointBytes (InvalidArgument, nothing read, never a hang); a truncated file, wrong magic,
// a checksum mismatch or a payload that does not parse (Corruption); another format version, an
// invalid config, weights or optimiser state of the wrong size or not finite, or a game
// or shape other than `expectations` asks for (InvalidArgument).
Result<Checkpoint> LoadCheckpoint(const std::string& path,
                                  const CheckpointExpectations& expectations = {},
                                  FileSystem& file_system = PosixFileSystem());

// What a run may do with a checkpoint file that already exists at its path.
enum class ExistingCheckpoint {
  kRefuse,  // a fresh run: an existing file is an error, so no earlier run's work is lost
  kReuse,   // --resume (it is read) or --force (it is overwritten)
};

// Checks, at the start of a run, that its checkpoint can be written at the end: the
// folder exists and accepts new files (tried, not guessed from permission bits; IoError
// otherwise), `path` names nothing or a regular file (CheckReplaceableFile: a link, a FIFO,
// a device or a directory is InvalidArgument "required a regular file, got a FIFO", whatever
// `existing` says), and it is not an existing file unless `existing` is kReuse
// (FailedPrecondition, naming the options that allow it). Every program that writes a
// checkpoint calls this before it starts anything, and takes both refusals as usage errors
// (cli::ExitStatusOf). Then removes the temporary files an
// earlier, killed writer of this same path left behind (`<path>.tmp.<pid>.<n>` of a process no
// longer alive). Returns the number of temporary files removed through `removed` when not null.
Status PrepareCheckpointPath(const std::string& path, ExistingCheckpoint existing,
                             int* removed = nullptr, FileSystem& file_system = PosixFileSystem());

// The in-memory forms of the file, for callers that move checkpoints other than through a
// file (and for tests): the header and payload bytes, and their check. `origin` names the
// bytes in error messages.
Result<std::string> SerializeCheckpoint(const Checkpoint& checkpoint);
Result<Checkpoint> ParseCheckpoint(std::span<const char> bytes, const std::string& origin,
                                   const CheckpointExpectations& expectations = {});

}  // namespace taxirl
