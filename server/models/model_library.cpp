#include "models/model_library.hpp"
#include "security/secrets.hpp"

#include <cstdio>

#include <algorithm>
#include <chrono>

#include "mien/model/rig_table.hpp"
#include "sessions/session_service.hpp"

namespace mien::models {
namespace {

int64_t now_seconds() {
  return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::span<const uint8_t> bytes_of(const std::string& s) {
  return {reinterpret_cast<const uint8_t*>(s.data()), s.size()};
}

}  // namespace

ModelLibrary::ModelLibrary(std::shared_ptr<const FaceModel> reference, std::shared_ptr<storage::Store> store,
                           std::filesystem::path texture_cache, AvatarLimits limits)
    : reference_(std::move(reference)),
      store_(std::move(store)),
      texture_cache_(std::move(texture_cache)),
      limits_(limits) {}

Result<ModelEntry> ModelLibrary::read(const storage::ModelRow& stored) const {
  const std::filesystem::path textures = texture_cache_ / stored.id;
  std::error_code ec;
  std::filesystem::remove_all(textures, ec);
  std::filesystem::create_directories(textures, ec);
  if (ec) {
    // The operator sees where; a client is never told the server's paths.
    std::fprintf(stderr, "mien serve: cannot create %s: %s\n", textures.string().c_str(), ec.message().c_str());
    return Error{"the server could not make room for the model's textures (" + ec.message() + ")"};
  }
  auto loaded = load_avatar(bytes_of(stored.glb), *reference_, stored.name, textures, limits_);
  if (!loaded.ok()) {
    std::filesystem::remove_all(textures, ec);
    Error e = loaded.error();
    e.code = ErrorCode::invalid_input;
    if (e.issues.empty()) e.issues = {{"", e.message}};
    e.message = "the file is not an avatar Mien can read: " + e.message;
    return e;
  }
  ModelEntry entry{.id = stored.id,
                   .name = stored.name,
                   .created_at = stored.created_at,
                   .file_bytes = stored.glb.size(),
                   // The same on every replica, and new with each mapping.
                   .rig_tag = stored.id.substr(0, 8) + "." + std::to_string(stored.revision),
                   .model = *loaded,
                   .derived = *loaded};
  if (!stored.mapping.empty()) {
    InputIssues issues;
    auto table = parse_json(stored.mapping, issues);
    auto rigged = table ? model_with_rig(*entry.derived, JsonReader(*table, issues)) : nullptr;
    if (!rigged) return Error{"its stored mapping: " + issues_error(issues).message};
    entry.model = rigged;
    entry.mapping_edited = true;
  }
  return entry;
}

Result<std::vector<std::string>> ModelLibrary::load() {
  std::vector<std::string> problems;
  if (!store_) return problems;
  // The cache is derived from the database: start it afresh so that no deleted model's files linger.
  std::error_code ec;
  std::filesystem::remove_all(texture_cache_, ec);
  auto stored = store_->model_revisions();
  if (!stored.ok()) return stored.error();
  for (const auto& [id, revision] : *stored) {
    auto row = store_->model(id);
    if (!row.ok()) return row.error();
    if (!*row) continue;  // deleted meanwhile, through another replica
    auto entry = read(**row);
    if (!entry.ok()) {
      problems.push_back("model " + id + " (" + (*row)->name + ") no longer loads: " + entry.error().message);
      continue;
    }
    std::lock_guard lock(mutex_);
    models_[id] = {std::move(entry).value(), (*row)->token_sha256, (*row)->revision};
  }
  return problems;
}

void ModelLibrary::sync(const std::string& id) const {
  if (!store_ || !store_->shared() || id.empty() || id == kDefaultModelId) return;
  auto revision = store_->model_revision(id);
  if (!revision.ok()) return;  // the database is away: the cached copy is the best there is
  {
    std::lock_guard lock(mutex_);
    const auto found = models_.find(id);
    if (!*revision) {
      if (found != models_.end()) {
        models_.erase(found);
        std::error_code ec;
        std::filesystem::remove_all(texture_cache_ / id, ec);
      }
      return;
    }
    if (found != models_.end() && found->second.revision == **revision) return;
  }
  auto row = store_->model(id);
  if (!row.ok() || !*row) return;
  auto entry = read(**row);
  if (!entry.ok()) return;
  std::lock_guard lock(mutex_);
  models_[id] = {std::move(entry).value(), (*row)->token_sha256, (*row)->revision};
}

void ModelLibrary::sync_all() const {
  if (!store_ || !store_->shared()) return;
  auto stored = store_->model_revisions();
  if (!stored.ok()) return;
  std::vector<std::string> known;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, model] : models_) known.push_back(id);
  }
  for (const auto& [id, revision] : *stored) sync(id);
  for (const std::string& id : known)
    if (std::none_of(stored->begin(), stored->end(), [&](const auto& row) { return row.first == id; })) sync(id);
}

Result<Upload> ModelLibrary::add(const std::string& glb, const std::string& name) {
  {
    auto stored = store_ && store_->shared() ? store_->count_models() : Result<int64_t>(0);
    std::lock_guard lock(mutex_);
    if (std::max(models_.size(), size_t(stored.ok() ? *stored : 0)) >= kMaxModels)
      return Error{"the server keeps " + std::to_string(kMaxModels) + " uploaded models at most; delete some first",
                   ErrorCode::insufficient_storage};
  }
  storage::ModelRow row;
  row.id = secrets::random_hex(16);
  const std::string token = secrets::random_token(32);
  row.token_sha256 = secrets::sha256_hex(token);
  row.name = name;
  row.created_at = now_seconds();
  row.glb = glb;
  // Read before it is stored: what the database holds always loads.
  auto entry = read(row);
  if (!entry.ok()) return entry.error();
  if (store_)
    if (Status s = store_->insert_model(row); !s.ok()) return s.error();
  std::lock_guard lock(mutex_);
  models_[row.id] = {*entry, row.token_sha256, row.revision};
  return Upload{std::move(entry).value(), token};
}

std::optional<ModelEntry> ModelLibrary::get(const std::string& id) const {
  if (id == kDefaultModelId || id.empty())
    return ModelEntry{.id = kDefaultModelId,
                      .name = reference_->name,
                      .builtin = true,
                      .rig_tag = "",
                      .model = reference_,
                      .derived = reference_};
  sync(id);
  std::lock_guard lock(mutex_);
  const auto found = models_.find(id);
  if (found == models_.end()) return std::nullopt;
  return found->second.entry;
}

std::shared_ptr<const FaceModel> ModelLibrary::face(const std::string& id) const {
  auto entry = get(id);
  return entry ? entry->model : reference_;
}

std::string ModelLibrary::rig_tag(const std::string& id) const {
  sync(id);
  std::lock_guard lock(mutex_);
  const auto found = models_.find(id);
  return found == models_.end() ? std::string() : found->second.entry.rig_tag;
}

std::vector<ModelEntry> ModelLibrary::list() const {
  std::vector<ModelEntry> out{*get(kDefaultModelId)};
  sync_all();
  std::lock_guard lock(mutex_);
  for (const auto& [id, stored] : models_) out.push_back(stored.entry);
  std::stable_sort(out.begin() + 1, out.end(),
                   [](const ModelEntry& a, const ModelEntry& b) { return a.created_at < b.created_at; });
  return out;
}

ModelAccess ModelLibrary::check(const std::string& id, const std::optional<std::string>& bearer) const {
  if (id == kDefaultModelId) return ModelAccess::builtin;
  sync(id);
  std::lock_guard lock(mutex_);
  const auto found = models_.find(id);
  if (found == models_.end()) return ModelAccess::no_model;
  if (!bearer) return ModelAccess::missing_token;
  return secrets::sha256_hex(*bearer) == found->second.token_sha256 ? ModelAccess::granted : ModelAccess::wrong_token;
}

Status ModelLibrary::remove(const std::string& id) {
  if (store_)
    if (Status s = store_->remove_model(id); !s.ok()) return s;
  std::lock_guard lock(mutex_);
  models_.erase(id);
  std::error_code ec;
  std::filesystem::remove_all(texture_cache_ / id, ec);
  return Status::success();
}

Result<ModelEntry> ModelLibrary::set_mapping(const std::string& id, const nlohmann::json* table, InputIssues& issues) {
  std::shared_ptr<const FaceModel> derived;
  sync(id);
  {
    std::lock_guard lock(mutex_);
    const auto found = models_.find(id);
    if (found == models_.end()) return Error{"no model " + id, ErrorCode::not_found};
    derived = found->second.entry.derived;
  }
  std::shared_ptr<const FaceModel> rigged = derived;
  if (table) {
    rigged = model_with_rig(*derived, JsonReader(*table, issues));
    if (!rigged) return Error{"the mapping has problems", ErrorCode::invalid_input};
  }
  std::lock_guard lock(mutex_);
  const auto found = models_.find(id);
  if (found == models_.end()) return Error{"no model " + id, ErrorCode::not_found};
  int64_t revision = found->second.revision + 1;
  if (store_) {
    auto stored = store_->set_model_mapping(id, table ? rig_table(*rigged).dump() : std::string());
    if (!stored.ok()) return stored.error();
    if (!*stored) return Error{"no model " + id, ErrorCode::not_found};
    revision = **stored;
  }
  found->second.revision = revision;
  found->second.entry.model = rigged;
  found->second.entry.mapping_edited = table != nullptr;
  found->second.entry.rig_tag = id.substr(0, 8) + "." + std::to_string(revision);
  return found->second.entry;
}

}  // namespace mien::models
