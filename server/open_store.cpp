// The backend choice: open_store (and Store::open) open the SQLite store or,
// for a postgres:// URI, the PostgreSQL one. Above both backends, which
// implement server/store.h.
#include "server/store.h"

#include "server/store_sqlite.h"
#ifdef CAPTURE_HAVE_POSTGRES
#include "server/store_postgres.h"
#endif

namespace capture::server {

std::unique_ptr<Store> Store::open(const std::string& data_dir, Sync sync, std::string& error) {
  return SqliteStore::open(data_dir, sync, error);
}

std::unique_ptr<Store> open_store(const StoreOptions& o, std::string& error) {
  if (o.uri.empty() || o.uri == "sqlite" || o.uri == "default") return SqliteStore::open(o.data_dir, o.sync, error);
  if (is_postgres_uri(o.uri)) {
#ifdef CAPTURE_HAVE_POSTGRES
    return PostgresStore::open(o, error);
#else
    error = "--store " + redact_uri(o.uri) + ": this server was built without PostgreSQL (libpq)";
    return nullptr;
#endif
  }
  error = "--store " + redact_uri(o.uri) + ": must be sqlite or a postgres:// / postgresql:// URI";
  return nullptr;
}

}  // namespace capture::server
