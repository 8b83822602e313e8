// The faces a server animates: the built-in head ("default") and the avatars people upload.
// An upload is read once to check it (mien/io/avatar.hpp), stored as it came in the database with
// its rig's mapping when edited, and read again at start-up; the textures it embeds are written
// to a cache folder under the data directory, rebuilt on every start. With several replicas on
// PostgreSQL, a model's revision in the database is checked before its cached copy is used, so
// an upload, a mapping edit or a deletion through one replica is what the next request to any
// other sees.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mien/base/error.hpp"
#include "mien/base/json_reader.hpp"
#include "mien/io/avatar.hpp"
#include "mien/model/face_model.hpp"
#include "storage/store.hpp"

namespace mien::models {

inline const std::string kDefaultModelId = "default";
// Uploaded models one server keeps: each is up to AvatarLimits::max_bytes in the database and
// its decoded mesh in memory.
inline constexpr size_t kMaxModels = 64;

struct ModelEntry {
  std::string id;
  std::string name;
  bool builtin = false;
  int64_t created_at = 0;  // unix seconds
  size_t file_bytes = 0;   // the .glb as uploaded
  bool mapping_edited = false;
  std::string rig_tag;                       // changes with the rig: part of the ETags of what the model draws
  std::shared_ptr<const FaceModel> model;    // with its rig (the edited mapping, if any)
  std::shared_ptr<const FaceModel> derived;  // with the rig derived from the file's names
};

// What an upload answers: the entry and the bearer token that may change or delete it (shown once).
struct Upload {
  ModelEntry entry;
  std::string token;
};

enum class ModelAccess { granted, missing_token, wrong_token, no_model, builtin };

class ModelLibrary {
 public:
  // `reference` is the built-in head: its parameters are every model's. Textures go under
  // `texture_cache`. `store` may be null (a library that keeps nothing, for tests).
  ModelLibrary(std::shared_ptr<const FaceModel> reference, std::shared_ptr<storage::Store> store,
               std::filesystem::path texture_cache, AvatarLimits limits = {});

  // Reads every stored model. One that no longer loads (a newer file from a downgraded server)
  // stays stored and is reported in the returned messages, one each, instead of stopping the start.
  Result<std::vector<std::string>> load();

  // Reads `glb` as an avatar and stores it: invalid_input with the reader's reason when it is not
  // one, busy when the library is full.
  Result<Upload> add(const std::string& glb, const std::string& name);
  std::optional<ModelEntry> get(const std::string& id) const;
  // The model a session names: the built-in head for "" (and for a model gone since).
  std::shared_ptr<const FaceModel> face(const std::string& id) const;
  std::string rig_tag(const std::string& id) const;  // "" for the built-in head
  std::vector<ModelEntry> list() const;              // the built-in head first, then uploads oldest first
  ModelAccess check(const std::string& id, const std::optional<std::string>& bearer) const;
  Status remove(const std::string& id);

  // Replaces the rig with `table` (mien/model/rig_table.hpp); its problems are issues and change
  // nothing. A null table goes back to the rig derived from the file.
  Result<ModelEntry> set_mapping(const std::string& id, const nlohmann::json* table, InputIssues& issues);

  const AvatarLimits& limits() const { return limits_; }

 private:
  struct Stored {
    ModelEntry entry;
    std::string token_sha256;
    int64_t revision = 1;
  };
  Result<ModelEntry> read(const storage::ModelRow& stored) const;
  // Brings the cached copy of `id` up to the database's (shared databases only).
  void sync(const std::string& id) const;
  void sync_all() const;

  std::shared_ptr<const FaceModel> reference_;
  std::shared_ptr<storage::Store> store_;
  std::filesystem::path texture_cache_;
  AvatarLimits limits_;
  mutable std::mutex mutex_;
  mutable std::map<std::string, Stored> models_;
};

}  // namespace mien::models
