// taxi keygen: writes a CURVE key pair (SPEC 6) for a learner or a worker:
// DIR/NAME.key (both keys, mode 0600) and DIR/NAME.pub (the public key, to hand out).
#include <filesystem>
#include <iostream>

#include "common/cli/cli.h"
#include "common/files/key_files.h"
#include "common/wire/transport.h"
#include "deploy/cli/commands.h"

namespace taxirl::commands {

int Keygen(int argc, const char* const* argv) {
  CLI::App app("Write a CURVE key pair: DIR/NAME.key (secret) and DIR/NAME.pub.", argv[0]);
  bool quiet = false;
  bool force = false;
  std::string directory;
  std::string name = "taxirl";
  cli::AddStandardOptions(&app, &quiet);
  app.add_option("--out", directory, "Folder to write the key files to (made if missing)")
      ->required();
  app.add_option("--name", name, "File name of the pair, without extension")->capture_default_str();
  app.add_flag("--force", force, "Overwrite an existing key pair");
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  if (name.empty() || name.find('/') != std::string::npos) {
    std::cerr << argv[0] << ": error: --name: required a file name without '/', got '" << name
              << "'\n";
    return cli::kExitUsage;
  }
  cli::PrintEffectiveOptions(app, quiet);

  const std::filesystem::path secret = std::filesystem::path(directory) / (name + ".key");
  std::error_code error;
  std::filesystem::create_directories(directory, error);
  if (error) {
    std::cerr << argv[0] << ": cannot make " << directory << ": " << error.message() << "\n";
    return cli::kExitFailure;
  }
  const bool exists = std::filesystem::exists(secret, error);
  if (error) {
    std::cerr << argv[0] << ": cannot check " << secret.string() << ": " << error.message() << "\n";
    return cli::kExitFailure;
  }
  if (exists && !force) {
    std::cerr << argv[0] << ": " << secret.string() << " exists; --force overwrites it\n";
    return cli::kExitFailure;
  }
  auto keys = GenerateCurveKeyPair();
  if (!keys.ok()) {
    std::cerr << argv[0] << ": " << keys.status().message() << "\n";
    return cli::kExitFailure;
  }
  if (Status status = WriteCurveKeyFiles(directory, name, *keys); !status.ok()) {
    std::cerr << argv[0] << ": " << status.message() << "\n";
    return cli::kExitFailure;
  }
  std::cout << "wrote " << secret.string() << " (keep it secret) and "
            << (std::filesystem::path(directory) / (name + ".pub")).string() << "\n"
            << "public key: " << keys->public_key << "\n";
  return cli::kExitOk;
}

}  // namespace taxirl::commands
