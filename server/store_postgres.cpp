#include "server/store_postgres.h"

namespace capture::server {
// Placeholder until the PostgreSQL backend lands (same branch, next commits).
std::unique_ptr<PostgresStore> PostgresStore::open(const StoreOptions& o, std::string& error) {
  error = "--store " + redact_uri(o.uri) + ": the PostgreSQL store is not implemented yet";
  return nullptr;
}
}  // namespace capture::server
