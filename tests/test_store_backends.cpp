// The store's contract on both backends: the same cases against
// SQLite and against a real PostgreSQL (a throw-away cluster on 127.0.0.1,
// tests/pg_cluster.h). Insert / get / list / idempotency across "replicas"
// (two store objects on one database), claim / renew / expiry, fencing,
// re-queue, chunks, sweeps, change versions; then what is backend-specific:
// the SQLite migration to schema version 1, concurrent PostgreSQL
// migrations, and a PostgreSQL restart in the middle of use.
#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <sqlite3.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <thread>

#include "server/store.h"
#include "tests/store_util.h"
#include "server/store_postgres.h"
#include "tests/pg_cluster.h"

using namespace capture::server;
using capture::server::store_test::record;
using capture::server::store_test::trajectory_of;
using capture::testing::PgCluster;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

/// One cluster for the whole binary, started on first use; a database per test.
PgCluster& cluster() {
  static PgCluster pg;
  return pg;
}

bool start_cluster(std::string& why) {
  if (!PgCluster::available(why)) return false;
  return cluster().start(why);
}

std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string n = std::string(info->test_suite_name()) + "_" + info->name();
  std::string out;
  for (char c : n) out += std::isalnum(static_cast<unsigned char>(c)) ? static_cast<char>(std::tolower(c)) : '_';
  return out.substr(0, 60);
}



class StoreBackend : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (GetParam() == "postgres") {
      std::string why;
      if (!PgCluster::available(why)) GTEST_SKIP() << why;
      ASSERT_TRUE(start_cluster(why)) << why;
      uri_ = cluster().create_database(test_name(), why);
      ASSERT_FALSE(uri_.empty()) << why;
    } else {
      dir_ = (fs::temp_directory_path() / ("capture_backends_" + test_name() + "_" + std::to_string(::getpid()))).string();
      fs::remove_all(dir_);
    }
    store_ = open();
    ASSERT_TRUE(store_);
  }
  void TearDown() override {
    store_.reset();
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  /// Another store object on the same database (a second replica; SQLite: the same object).
  std::unique_ptr<Store> open() {
    StoreOptions o;
    o.uri = GetParam() == "postgres" ? uri_ : "sqlite";
    o.data_dir = dir_;
    o.statement_timeout_ms = 5000;
    std::string err;
    auto s = open_store(o, err);
    EXPECT_TRUE(s) << err;
    return s;
  }
  bool pg() const { return GetParam() == "postgres"; }
  RunRecord insert(const std::string& id, const std::string& request_id = "") {
    RunRecord r = record(id, request_id);
    std::string err;
    int code = 0;
    EXPECT_TRUE(store_->insert(r, err, code)) << err;
    return r;
  }
  std::string dir_, uri_;
  std::unique_ptr<Store> store_;
};

TEST_P(StoreBackend, InsertGetListAndPerOwnerIdempotencyKeys) {
  EXPECT_STREQ(store_->backend(), GetParam().c_str());
  RunRecord a = insert("a", "req-1"), b = insert("b"), c = insert("c", "req-2");
  EXPECT_LT(a.seq, b.seq);
  EXPECT_LT(b.seq, c.seq);
  auto got = store_->get("a");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->scenario, a.scenario);  // bytes with a NUL survive
  EXPECT_EQ(got->state, RunStateCode::kQueued);
  EXPECT_EQ(got->owner, "local");
  EXPECT_EQ(got->request_id, "req-1");
  EXPECT_EQ(got->epoch, 0);
  EXPECT_GT(got->version, 0);
  EXPECT_FALSE(store_->get("nope"));
  const auto all = store_->list(0, 0, 10);
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].id, "c");  // newest first
  EXPECT_EQ(store_->list(0, c.seq, 10).size(), 2u);
  EXPECT_EQ(store_->list(static_cast<int>(RunStateCode::kDone), 0, 10).size(), 0u);
  EXPECT_EQ(store_->unfinished().size(), 3u);
  // The same key again: refused by the unique index, and insert_or_get returns the stored run.
  RunRecord dup = record("a2", "req-1");
  std::string err;
  int code = 0;
  EXPECT_FALSE(store_->insert(dup, err, code));
  EXPECT_EQ(code, kStoreConstraint) << err;
  bool existed = false;
  ASSERT_TRUE(store_->insert_or_get(dup, existed, err, code)) << err;
  EXPECT_TRUE(existed);
  EXPECT_EQ(dup.id, "a");
  // Keys are per owner.
  RunRecord other = record("a3", "req-1", "someone-else");
  EXPECT_TRUE(store_->insert(other, err, code)) << err;
  ASSERT_TRUE(store_->find_by_request_id("someone-else", "req-1"));
  EXPECT_EQ(store_->find_by_request_id("someone-else", "req-1")->id, "a3");
  EXPECT_EQ(store_->find_by_request_id("local", "req-1")->id, "a");
}

TEST_P(StoreBackend, ConcurrentInsertsWithOneRequestIdOnTwoReplicasGiveOneRun) {
  auto second = pg() ? open() : nullptr;  // PostgreSQL: two replicas' stores; SQLite: one process
  Store& s2 = second ? *second : *store_;
  constexpr int kKeys = 12, kPerKey = 4;
  std::vector<std::string> got(kKeys * kPerKey);
  std::atomic<int> failures{0}, existed_count{0};
  std::vector<std::thread> ts;
  for (int t = 0; t < kKeys * kPerKey; ++t)
    ts.emplace_back([&, t] {
      Store& s = t % 2 ? s2 : *store_;
      RunRecord r = record("id" + std::to_string(t), "key-" + std::to_string(t / kPerKey));
      bool existed = false;
      std::string err;
      int code = 0;
      if (!s.insert_or_get(r, existed, err, code)) ++failures;
      if (existed) ++existed_count;
      got[static_cast<std::size_t>(t)] = r.id;
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(existed_count.load(), kKeys * (kPerKey - 1));
  EXPECT_EQ(store_->list(0, 0, 1000).size(), static_cast<std::size_t>(kKeys));
  for (int k = 0; k < kKeys; ++k) {
    std::set<std::string> ids;
    for (int j = 0; j < kPerKey; ++j) ids.insert(got[static_cast<std::size_t>(k * kPerKey + j)]);
    EXPECT_EQ(ids.size(), 1u) << "key " << k;  // every caller of one key got the one run
  }
}

TEST_P(StoreBackend, ClaimTakesTheOldestQueuedRunAndAnExpiredLeaseIsTakenOver) {
  insert("r1");
  insert("r2");
  auto b = pg() ? open() : nullptr;
  Store& other = b ? *b : *store_;
  std::optional<Claim> c1, c2, none;
  // The lease must outlive the steps until the renewal (a loaded ASan stage): 1.5 s, then waited out.
  ASSERT_EQ(store_->claim("replica-a", 1500ms, c1), Store::Result::kOk);
  ASSERT_TRUE(c1);
  EXPECT_EQ(c1->run.id, "r1");
  EXPECT_EQ(c1->run.state, RunStateCode::kRunning);
  EXPECT_EQ(c1->lease.attempt, 1);
  EXPECT_EQ(c1->lease.epoch, 1);
  EXPECT_EQ(c1->run.lease_owner, "replica-a");
  EXPECT_GT(c1->run.start_time_ns, 0);
  ASSERT_EQ(other.claim("replica-b", 10s, c2), Store::Result::kOk);
  ASSERT_TRUE(c2);
  EXPECT_EQ(c2->run.id, "r2");
  // Nothing queued, r1's lease alive: nothing to take.
  ASSERT_EQ(other.claim("replica-b", 10s, none), Store::Result::kOk);
  EXPECT_FALSE(none);
  // Renewed, it stays; after its ttl passes unrenewed, another replica takes it over.
  Lease a = c1->lease;
  ASSERT_EQ(store_->renew(a, 300ms), Store::Result::kOk);
  ASSERT_TRUE(store_->append_chunk(a, 0, "partial of attempt 1") == Store::Result::kOk);
  std::this_thread::sleep_for(450ms);
  std::optional<Claim> taken;
  ASSERT_EQ(other.claim("replica-b", 10s, taken), Store::Result::kOk);
  ASSERT_TRUE(taken);
  EXPECT_EQ(taken->run.id, "r1");
  EXPECT_EQ(taken->lease.attempt, 2);
  EXPECT_EQ(taken->lease.epoch, 2);
  EXPECT_EQ(taken->run.lease_owner, "replica-b");
  EXPECT_FALSE(store_->read_chunks("r1", [](const std::string&) { return true; }));  // the dead attempt's chunks: gone
  // The old holder is fenced everywhere.
  EXPECT_EQ(store_->renew(a, 10s), Store::Result::kFenced);
  EXPECT_EQ(store_->last_code(), kStoreFenced);
  EXPECT_EQ(store_->append_chunk(a, 0, "stale"), Store::Result::kFenced);
  EXPECT_EQ(store_->finish(a, RunStateCode::kDone, 5, "stale summary", "", 1.0, 1, "stale"), Store::Result::kFenced);
  EXPECT_EQ(store_->requeue(a), Store::Result::kFenced);
  EXPECT_FALSE(store_->read_chunks("r1", [](const std::string&) { return true; }));
  // claim_run: a run that is running under a live lease cannot be taken.
  std::optional<Claim> specific;
  ASSERT_EQ(store_->claim_run("r2", "replica-a", 10s, specific), Store::Result::kOk);
  EXPECT_FALSE(specific);
  // The new holder completes it, once.
  Lease l = taken->lease;
  ASSERT_EQ(other.append_chunk(l, 0, "t,x\n"), Store::Result::kOk);
  ASSERT_EQ(other.finish(l, RunStateCode::kDone, 9, "summary", "", 2.5, 1, "0,1\n"), Store::Result::kOk);
  EXPECT_EQ(other.finish(l, RunStateCode::kFailed, 10, "", "again", 0, 0, ""), Store::Result::kFenced);
  auto r1 = store_->get("r1");
  ASSERT_TRUE(r1);
  EXPECT_EQ(r1->state, RunStateCode::kDone);
  EXPECT_EQ(r1->summary, "summary");
  EXPECT_EQ(r1->sim_time, 2.5);
  EXPECT_EQ(r1->attempts, 2);
  EXPECT_EQ(r1->lease_owner, "");
  EXPECT_EQ(trajectory_of(*store_, "r1"), "t,x\n0,1\n");
  EXPECT_EQ(store_->renew(l, 10s), Store::Result::kFenced);  // ended: the lease is gone
}

TEST_P(StoreBackend, ACancellationAskedOfAHolderThatDiedReachesTheNextClaim) {
  insert("r1");
  std::optional<Claim> c1, c2;
  ASSERT_EQ(store_->claim("replica-a", 200ms, c1), Store::Result::kOk);
  ASSERT_TRUE(c1);
  EXPECT_FALSE(c1->run.cancel_requested);
  ASSERT_TRUE(store_->request_cancel("r1"));  // CancelRun on another replica; replica-a dies before its renewal
  std::this_thread::sleep_for(350ms);
  auto b = pg() ? open() : nullptr;
  Store& other = b ? *b : *store_;
  ASSERT_EQ(other.claim("replica-b", 10s, c2), Store::Result::kOk);
  ASSERT_TRUE(c2);
  EXPECT_EQ(c2->run.id, "r1");
  EXPECT_EQ(c2->lease.attempt, 2);
  EXPECT_TRUE(c2->run.cancel_requested);  // the new holder ends it CANCELLED
  bool cancel = false;
  Lease l = c2->lease;
  ASSERT_EQ(other.renew(l, 10s, &cancel), Store::Result::kOk);
  EXPECT_TRUE(cancel);
  ASSERT_EQ(other.finish(l, RunStateCode::kCancelled, 9, "", "", 0.1, 0, ""), Store::Result::kOk);
  EXPECT_EQ(store_->get("r1")->state, RunStateCode::kCancelled);
}

TEST_P(StoreBackend, AnExpiredRunningRunIsClaimedBeforeNewerQueuedOnes) {
  insert("r1");
  std::optional<Claim> c1;
  ASSERT_EQ(store_->claim("replica-a", 200ms, c1), Store::Result::kOk);
  ASSERT_TRUE(c1);
  insert("r2");
  insert("r3");
  std::this_thread::sleep_for(350ms);  // replica-a died: r1's lease expired, r2 and r3 wait QUEUED
  EXPECT_EQ(store_->count_runs(RunStateCode::kQueued), 2);
  EXPECT_EQ(store_->count_runs(RunStateCode::kRunning), 1);
  EXPECT_EQ(store_->count_runs(RunStateCode::kDone), 0);
  std::vector<std::string> order;
  for (int i = 0; i < 3; ++i) {
    std::optional<Claim> c;
    ASSERT_EQ(store_->claim("replica-b", 10s, c), Store::Result::kOk);
    ASSERT_TRUE(c);
    order.push_back(c->run.id);
  }
  EXPECT_EQ(order, (std::vector<std::string>{"r1", "r2", "r3"}));
  std::optional<Claim> none;
  ASSERT_EQ(store_->claim("replica-b", 10s, none), Store::Result::kOk);
  EXPECT_FALSE(none);
}

TEST_P(StoreBackend, ConcurrentFinishesUnderOneLeaseCommitExactlyOne) {
  insert("f");
  std::optional<Claim> c;
  ASSERT_EQ(store_->claim("a", 10s, c), Store::Result::kOk);
  ASSERT_TRUE(c);
  auto b = pg() ? open() : nullptr;
  std::atomic<int> ok{0}, fenced{0}, other{0};
  std::vector<std::thread> ts;
  for (int t = 0; t < 8; ++t)
    ts.emplace_back([&, t] {
      Store& s = (t % 2 && b) ? *b : *store_;
      const auto r = s.finish(c->lease, RunStateCode::kDone, 100 + t, "summary-" + std::to_string(t), "", t, 0,
                              "chunk-" + std::to_string(t));
      (r == Store::Result::kOk ? ok : r == Store::Result::kFenced ? fenced : other)++;
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(ok.load(), 1);
  EXPECT_EQ(fenced.load(), 7);
  EXPECT_EQ(other.load(), 0);
  auto r = store_->get("f");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, RunStateCode::kDone);
  // The committed summary and the stored trajectory are the same finisher's.
  ASSERT_EQ(r->summary.rfind("summary-", 0), 0u);
  EXPECT_EQ(trajectory_of(*store_, "f"), "chunk-" + r->summary.substr(8));
}

TEST_P(StoreBackend, ConcurrentClaimsTakeEachRunOnce) {
  constexpr int kRuns = 40;
  for (int i = 0; i < kRuns; ++i) insert("q" + std::to_string(i));
  std::vector<std::unique_ptr<Store>> replicas;
  for (int i = 0; i < 3 && pg(); ++i) replicas.push_back(open());
  std::mutex m;
  std::map<std::string, int> claimed;
  std::vector<std::thread> ts;
  for (int t = 0; t < 6; ++t)
    ts.emplace_back([&, t] {
      Store& s = replicas.empty() ? *store_ : *replicas[static_cast<std::size_t>(t) % replicas.size()];
      for (;;) {
        std::optional<Claim> c;
        if (s.claim("w" + std::to_string(t), 30s, c) != Store::Result::kOk || !c) return;
        std::lock_guard lk(m);
        ++claimed[c->run.id];
      }
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(claimed.size(), static_cast<std::size_t>(kRuns));
  for (const auto& [id, n] : claimed) EXPECT_EQ(n, 1) << id;
}

TEST_P(StoreBackend, RequeueUnderTheLeaseRemovesThePartialTrajectory) {
  insert("q");
  std::optional<Claim> c;
  ASSERT_EQ(store_->claim("a", 10s, c), Store::Result::kOk);
  ASSERT_TRUE(c);
  ASSERT_EQ(store_->append_chunk(c->lease, 0, "partial"), Store::Result::kOk);
  ASSERT_EQ(store_->requeue(c->lease), Store::Result::kOk);
  auto r = store_->get("q");
  EXPECT_EQ(r->state, RunStateCode::kQueued);
  EXPECT_EQ(r->lease_owner, "");
  EXPECT_FALSE(store_->read_chunks("q", [](const std::string&) { return true; }));
  EXPECT_EQ(store_->requeue(c->lease), Store::Result::kFenced);                 // no longer RUNNING
  EXPECT_EQ(store_->append_chunk(c->lease, 0, "late"), Store::Result::kFenced);  // nor writable
  std::optional<Claim> again;
  ASSERT_EQ(store_->claim_run("q", "b", 10s, again), Store::Result::kOk);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->lease.attempt, 2);
  EXPECT_EQ(again->lease.epoch, c->lease.epoch + 1);
  // Cancellation of a running run is asked through the store; the holder sees it on renew.
  EXPECT_TRUE(store_->request_cancel("q"));
  bool cancel = false;
  Lease l = again->lease;
  ASSERT_EQ(store_->renew(l, 10s, &cancel), Store::Result::kOk);
  EXPECT_TRUE(cancel);
  ASSERT_EQ(store_->finish(l, RunStateCode::kCancelled, 7, "", "cancelled", 0.5, 0, ""), Store::Result::kOk);
  EXPECT_FALSE(store_->request_cancel("q"));  // ended
  // The unfenced single-process calls keep their meaning.
  insert("u");
  EXPECT_TRUE(store_->mark_running("u", 5, 1));
  EXPECT_FALSE(store_->mark_running("u", 5, 1));
  EXPECT_TRUE(store_->append_chunk("u", 0, "x"));
  EXPECT_TRUE(store_->requeue("u"));
  EXPECT_FALSE(store_->read_chunks("u", [](const std::string&) { return true; }));
  EXPECT_TRUE(store_->cancel_queued("u", 9));
  EXPECT_FALSE(store_->cancel_queued("u", 9));
  EXPECT_FALSE(store_->requeue("u"));
  EXPECT_EQ(store_->get("u")->state, RunStateCode::kCancelled);
}

TEST_P(StoreBackend, ChunksRoundTripBytesInOrder) {
  insert("c");
  std::optional<Claim> c;
  ASSERT_EQ(store_->claim("a", 10s, c), Store::Result::kOk);
  std::string big(1 << 20, '\0');
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>(i * 131 % 251);
  ASSERT_EQ(store_->append_chunk(c->lease, 0, "t,x\n"), Store::Result::kOk);
  ASSERT_EQ(store_->append_chunk(c->lease, 1, big), Store::Result::kOk);
  ASSERT_EQ(store_->append_chunk(c->lease, 1, big), Store::Result::kOk);  // a retried write replaces by index
  ASSERT_EQ(store_->finish(c->lease, RunStateCode::kDone, 3, std::string("s\0m", 3), "", 1.0, 2, "end\n"),
            Store::Result::kOk);
  std::vector<std::string> chunks;
  ASSERT_TRUE(store_->read_chunks("c", [&](const std::string& x) {
    chunks.push_back(x);
    return true;
  }));
  ASSERT_EQ(chunks.size(), 3u);
  EXPECT_EQ(chunks[0], "t,x\n");
  EXPECT_TRUE(chunks[1] == big);
  EXPECT_EQ(chunks[2], "end\n");
  EXPECT_EQ(store_->get("c")->summary, std::string("s\0m", 3));
  int seen = 0;  // a reader that stops early
  store_->read_chunks("c", [&](const std::string&) { return ++seen < 2; });
  EXPECT_EQ(seen, 2);
  EXPECT_FALSE(store_->read_chunks("none", [](const std::string&) { return true; }));
}

TEST_P(StoreBackend, SweepsAreStoredWholeOrNotAtAll) {
  SweepRecord s;
  s.id = "sw1";
  s.request_id = "sweep-key";
  s.owner = "local";
  s.sweep = std::string("sweep\0bytes", 11);
  s.name = "base";
  s.points = 3;
  s.samples = 3;
  s.create_time_ns = 4;
  std::vector<RunRecord> runs;
  for (int k = 0; k < 3; ++k) {
    RunRecord r = record("sw1-" + std::to_string(k));
    r.sweep_id = "sw1";
    r.sweep_point = k;
    runs.push_back(r);
  }
  std::string err;
  int code = 0;
  ASSERT_TRUE(store_->insert_sweep(s, runs, err, code)) << err;
  EXPECT_GT(s.seq, 0);
  for (const auto& r : runs) EXPECT_GT(r.seq, 0);
  auto got = store_->get_sweep("sw1");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->sweep, s.sweep);
  EXPECT_EQ(got->points, 3);
  EXPECT_EQ(got->samples, 3);
  EXPECT_FALSE(got->cancel_requested);
  EXPECT_EQ(store_->find_sweep_by_request_id("local", "sweep-key")->id, "sw1");
  EXPECT_EQ(store_->list_sweeps(0, 10).size(), 1u);
  EXPECT_EQ(store_->unfinished_sweeps().size(), 1u);
  const auto samples = store_->sweep_samples("sw1");
  ASSERT_EQ(samples.size(), 3u);
  EXPECT_EQ(samples[2].point, 2);
  EXPECT_EQ(store_->list_sweep_runs("sw1", 0, 0, 10).size(), 3u);
  // A second sweep with the same key, and a run id that clashes: nothing of it is stored.
  SweepRecord s2 = s;
  s2.id = "sw2";
  std::vector<RunRecord> runs2{record("sw2-0")};
  runs2[0].sweep_id = "sw2";
  EXPECT_FALSE(store_->insert_sweep(s2, runs2, err, code));
  EXPECT_EQ(code, kStoreConstraint) << err;
  EXPECT_FALSE(store_->get_sweep("sw2"));
  EXPECT_FALSE(store_->get("sw2-0"));
  // Cancel: the request is kept, the queued samples end CANCELLED, the end is once.
  EXPECT_TRUE(store_->request_sweep_cancel("sw1"));
  std::optional<Claim> c;
  ASSERT_EQ(store_->claim_run("sw1-0", "a", 10s, c), Store::Result::kOk);
  ASSERT_TRUE(c);
  std::vector<std::string> cancelled;
  ASSERT_TRUE(store_->cancel_queued_many({"sw1-0", "sw1-1", "sw1-2", "no-such"}, 8, cancelled));
  EXPECT_EQ(std::set<std::string>(cancelled.begin(), cancelled.end()), (std::set<std::string>{"sw1-1", "sw1-2"}));
  const auto n = store_->sweep_counts("sw1");
  EXPECT_EQ(n[static_cast<int>(RunStateCode::kRunning)], 1);
  EXPECT_EQ(n[static_cast<int>(RunStateCode::kCancelled)], 2);
  EXPECT_TRUE(store_->get_sweep("sw1")->cancel_requested);
  EXPECT_TRUE(store_->finish_sweep("sw1", RunStateCode::kCancelled, 9, "stats"));
  EXPECT_FALSE(store_->finish_sweep("sw1", RunStateCode::kDone, 10, "again"));
  EXPECT_FALSE(store_->request_sweep_cancel("sw1"));
  EXPECT_EQ(store_->get_sweep("sw1")->statistics, "stats");
  EXPECT_TRUE(store_->unfinished_sweeps().empty());
}

TEST_P(StoreBackend, EveryChangeOfARunMovesItsVersion) {
  RunRecord a = insert("v1");
  insert("v2");
  const std::int64_t v0 = store_->get("v1")->version;
  EXPECT_EQ(v0, a.version);
  std::optional<Claim> c;
  ASSERT_EQ(store_->claim_run("v1", "a", 10s, c), Store::Result::kOk);
  const std::int64_t v1 = store_->get("v1")->version;
  EXPECT_GT(v1, v0);
  Lease l = c->lease;
  ASSERT_EQ(store_->renew(l, 10s), Store::Result::kOk);  // a renewal is not a change readers need
  EXPECT_EQ(store_->get("v1")->version, v1);
  ASSERT_EQ(store_->finish(l, RunStateCode::kDone, 1, "", "", 0, 0, ""), Store::Result::kOk);
  const std::int64_t v2 = store_->get("v1")->version;
  EXPECT_GT(v2, v1);
  auto changed = store_->changes_since(v0, 100);
  ASSERT_EQ(changed.size(), 2u);  // v2's insert, then v1's latest change, in version order
  EXPECT_EQ(changed[0].id, "v2");
  EXPECT_EQ(changed[1].id, "v1");
  EXPECT_EQ(changed[1].version, v2);
  changed = store_->changes_since(v1, 100);
  ASSERT_EQ(changed.size(), 1u);
  EXPECT_EQ(changed[0].id, "v1");
  EXPECT_EQ(store_->changes_since(0, 100).size(), 2u);
  std::string detail;
  EXPECT_TRUE(store_->integrity_check(detail)) << detail;
  EXPECT_TRUE(store_->ping(detail)) << detail;
}

INSTANTIATE_TEST_SUITE_P(Backends, StoreBackend, ::testing::Values("sqlite", "postgres"),
                         [](const auto& info) { return info.param; });

// ---- SQLite only ----

TEST(SqliteMigration, AStoreFromBeforeLeasesOpensAndGetsSchemaVersion1) {
  const std::string dir = (fs::temp_directory_path() / ("capture_prelease_" + std::to_string(::getpid()))).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string db_path = dir + "/capture.db";
  {
    // The layout before leases: no lease columns, user_version 0, one run RUNNING when it stopped.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
    const char* sql = R"(
      PRAGMA journal_mode=WAL;
      CREATE TABLE runs (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, request_id TEXT,
        state INTEGER NOT NULL, scenario BLOB NOT NULL, scenario_name TEXT NOT NULL DEFAULT '',
        create_time_ns INTEGER NOT NULL, start_time_ns INTEGER NOT NULL DEFAULT 0, end_time_ns INTEGER NOT NULL DEFAULT 0,
        failure TEXT NOT NULL DEFAULT '', summary BLOB NOT NULL DEFAULT x'', attempts INTEGER NOT NULL DEFAULT 0,
        sim_time REAL NOT NULL DEFAULT 0, owner TEXT NOT NULL DEFAULT '', robot_kind TEXT NOT NULL DEFAULT 'planar',
        joint_count INTEGER NOT NULL DEFAULT 0, sweep_id TEXT NOT NULL DEFAULT '', sweep_point INTEGER NOT NULL DEFAULT 0,
        sweep_solver INTEGER NOT NULL DEFAULT 0);
      INSERT INTO runs (id, state, scenario, create_time_ns, owner, attempts) VALUES ('done', 3, x'00', 5, 'local', 1);
      INSERT INTO runs (id, state, scenario, create_time_ns, owner, attempts) VALUES ('was-running', 2, x'00', 6, 'local', 1);
    )";
    ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  for (int pass = 0; pass < 2; ++pass) {  // the second open has nothing left to migrate
    std::string err;
    auto s = Store::open(dir, Store::Sync::kNormal, err);
    ASSERT_TRUE(s) << err;
    auto done = s->get("done");
    ASSERT_TRUE(done);
    EXPECT_EQ(done->state, RunStateCode::kDone);
    EXPECT_EQ(done->epoch, 0);
    EXPECT_GT(done->version, 0);
    if (pass == 0) {
      // A RUNNING run from before leases has no lease: claimable at once (it is re-run).
      std::optional<Claim> c;
      ASSERT_EQ(s->claim_run("was-running", "me", 10s, c), Store::Result::kOk);
      ASSERT_TRUE(c);
      EXPECT_EQ(c->lease.attempt, 2);
      EXPECT_EQ(c->lease.epoch, 1);
      ASSERT_EQ(s->finish(c->lease, RunStateCode::kDone, 7, "", "", 0, 0, ""), Store::Result::kOk);
    }
    EXPECT_GT(s->get("was-running")->version, done->version);
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, nullptr);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(st, 0), 1);
  sqlite3_finalize(st);
  sqlite3_close(db);
  fs::remove_all(dir);
}

// ---- PostgreSQL only ----

class PostgresOnly : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    if (!PgCluster::available(why)) GTEST_SKIP() << why;
    ASSERT_TRUE(start_cluster(why)) << why;
    uri_ = cluster().create_database(test_name(), why);
    ASSERT_FALSE(uri_.empty()) << why;
  }
  std::unique_ptr<PostgresStore> open(std::string& err, int statement_timeout_ms = 5000) {
    StoreOptions o;
    o.uri = uri_;
    o.statement_timeout_ms = statement_timeout_ms;
    o.connect_timeout_s = 2;
    return PostgresStore::open(o, err);
  }
  std::string uri_;
};

TEST_F(PostgresOnly, ReplicasStartingTogetherMigrateOnce) {
  constexpr int kReplicas = 6;
  std::vector<std::unique_ptr<PostgresStore>> stores(kReplicas);
  std::vector<std::string> errors(kReplicas);
  std::vector<std::thread> ts;
  for (int i = 0; i < kReplicas; ++i)
    ts.emplace_back([&, i] { stores[static_cast<std::size_t>(i)] = open(errors[static_cast<std::size_t>(i)]); });
  for (auto& t : ts) t.join();
  int migrated = 0;
  for (int i = 0; i < kReplicas; ++i) {
    ASSERT_TRUE(stores[static_cast<std::size_t>(i)]) << errors[static_cast<std::size_t>(i)];
    migrated += stores[static_cast<std::size_t>(i)]->migrated();
  }
  EXPECT_EQ(migrated, PostgresStore::kSchemaVersion);  // one replica applied it, the others found it done
  // Every one of them works on the one schema.
  for (int i = 0; i < kReplicas; ++i) {
    RunRecord r = record("m" + std::to_string(i));
    std::string err;
    int code = 0;
    EXPECT_TRUE(stores[static_cast<std::size_t>(i)]->insert(r, err, code)) << err;
  }
  EXPECT_EQ(stores[0]->list(0, 0, 100).size(), static_cast<std::size_t>(kReplicas));
  std::string detail;
  EXPECT_TRUE(stores[0]->integrity_check(detail)) << detail;
}

TEST(RedactUri, OnlyAnAllowListOfUriPartsIsShown) {
  // Shown: scheme, host, port, dbname, user and the allowed keys' values.
  EXPECT_EQ(redact_uri("postgresql://cap@db.example:5432/runs?sslmode=verify-full&sslrootcert=/ca.pem&connect_timeout=3"),
            "postgresql://cap@db.example:5432/runs?sslmode=verify-full&sslrootcert=/ca.pem&connect_timeout=3");
  // Every other value is ***, whatever the key is called or how it is encoded.
  for (const std::string q : {"pass%77ord=SECRET", "sslpassword=SECRET", "password=SECRET", "p%61ssword=SECRET",
                              "application_name=SECRET", "options=-c%20x%3DSECRET", "sslkey=/SECRET.key"}) {
    const std::string r = redact_uri("postgresql://cap@host/db?sslmode=require&" + q);
    EXPECT_EQ(r.find("SECRET"), std::string::npos) << q << " -> " << r;
    EXPECT_NE(r.find("sslmode=require"), std::string::npos) << r;
    EXPECT_NE(r.find("=***"), std::string::npos) << r;
  }
  EXPECT_EQ(redact_uri("postgres://u:pw@h/d?sslmode=require&password=x"), "postgres://u:***@h/d?sslmode=require&password=***");
  EXPECT_EQ(redact_uri("postgres://u:p@ss@h/d"), "postgres://u:***@h/d");  // the last '@' ends the user info
  EXPECT_EQ(redact_uri("invalid parameter \"password=x y\""), "invalid parameter \"password=*** y\"");
  EXPECT_EQ(redact_uri("invalid parameter \"pass%77ord=x\""), "invalid parameter \"pass%77ord=***\"");
  // Control characters never reach a log line or an error.
  EXPECT_EQ(redact_uri("postgresql://cap@h/d\x1b[2J").find('\x1b'), std::string::npos);
}

TEST(RedactUri, LibpqsParseErrorsNeverEchoTheUrisValues) {
  // libpq's URI parser quotes the piece it could not read ("invalid percent-encoded token:
  // \"SECRET%zz\""): a malformed escape after a password must not carry the password into the error.
  for (const std::string uri : {"postgresql://cap@127.0.0.1/db?password=SECRET%zz", "postgresql://cap:SECRET%zz@127.0.0.1/db",
                                "postgresql://cap@127.0.0.1/db?sslpassword=SECRET%zz", "postgresql://cap@127.0.0.1/db?options=SECRET%zz",
                                "postgresql://cap@[::1/db?password=SECRET"}) {
    StoreOptions o;
    o.uri = uri;
    std::string err;
    EXPECT_FALSE(open_store(o, err)) << uri;  // refused while parsing: nothing is contacted
    EXPECT_NE(err.find("not a valid PostgreSQL URI"), std::string::npos) << uri << " -> " << err;
    EXPECT_EQ(err.find("SECRET"), std::string::npos) << uri << " -> " << err;
  }
  EXPECT_EQ(redact_uri_parse_error("invalid percent-encoded token: \"SECRET%zz\""), "invalid percent-encoded token: \"***\"");
  EXPECT_EQ(redact_uri_parse_error("unterminated \"SECRET"), "unterminated \"***");
}

TEST_F(PostgresOnly, PasswordsAreRefusedInTheUriAndNeverEchoed) {
  StoreOptions o;
  o.uri = "postgresql://postgres:s3cret-pw@127.0.0.1:1/db?sslmode=disable";
  std::string err;
  EXPECT_FALSE(open_store(o, err));
  EXPECT_NE(err.find("password"), std::string::npos) << err;
  EXPECT_EQ(err.find("s3cret-pw"), std::string::npos) << err;
  o.uri = "postgresql://postgres@127.0.0.1:1/db?password=s3cret-pw";
  EXPECT_FALSE(open_store(o, err));
  EXPECT_EQ(err.find("s3cret-pw"), std::string::npos) << err;
  EXPECT_EQ(redact_uri("postgres://u:pw@h/d?sslmode=require&password=x"), "postgres://u:***@h/d?sslmode=require&password=***");
  EXPECT_EQ(redact_uri("invalid parameter \"password=x y\""), "invalid parameter \"password=*** y\"");
  // libpq decodes percent-encoded keys: pass%77ord is password, refused and never echoed.
  o.uri = "postgresql://cap@127.0.0.1:1/db?pass%77ord=SECRET-77";
  EXPECT_FALSE(open_store(o, err));
  EXPECT_NE(err.find("holds a password"), std::string::npos) << err;
  EXPECT_EQ(err.find("SECRET-77"), std::string::npos) << err;
  // sslpassword (the client key's passphrase) is a password too.
  o.uri = "postgresql://cap@127.0.0.1:1/db?sslpassword=SECRET-SSL";
  EXPECT_FALSE(open_store(o, err));
  EXPECT_NE(err.find("holds a password"), std::string::npos) << err;
  EXPECT_EQ(err.find("SECRET-SSL"), std::string::npos) << err;
  // A password file is read (trust authentication here ignores it) and never shown.
  const std::string pw = (fs::temp_directory_path() / ("capture_pw_" + std::to_string(::getpid()))).string();
  {
    std::ofstream(pw) << "file-secret-pw\n";
  }
  o.uri = uri_;
  o.password_file = pw;
  auto s = open_store(o, err);
  EXPECT_TRUE(s) << err;
  o.uri = "postgresql://postgres@127.0.0.1:1/nowhere?sslmode=disable";  // nothing listens on port 1
  o.connect_timeout_s = 2;
  EXPECT_FALSE(open_store(o, err));
  EXPECT_EQ(err.find("file-secret-pw"), std::string::npos) << err;
  EXPECT_NE(err.find("127.0.0.1"), std::string::npos) << err;
  fs::remove(pw);
}

TEST(PostgresTls, SslmodeVerifyFullChecksTheServersCertificate) {
  std::string why;
  if (!PgCluster::available(why)) GTEST_SKIP() << why;
  const fs::path pki = fs::temp_directory_path() / ("capture_pg_pki_" + std::to_string(::getpid()));
  fs::create_directories(pki);
  // A self-signed server certificate for 127.0.0.1, and an unrelated one (the wrong CA).
  for (const char* name : {"server", "other"}) {
    const std::string cmd = "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=127.0.0.1 "
                            "-addext subjectAltName=IP:127.0.0.1 -keyout " + (pki / name).string() + ".key -out " +
                            (pki / name).string() + ".crt >/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  PgCluster::Options o;
  o.ssl_cert = (pki / "server.crt").string();
  o.ssl_key = (pki / "server.key").string();
  PgCluster tls(o);
  ASSERT_TRUE(tls.start(why)) << why;
  std::string uri = tls.create_database("tls", why);
  ASSERT_FALSE(uri.empty()) << why;
  const std::string base = uri.substr(0, uri.find('?'));
  StoreOptions so;
  so.connect_timeout_s = 3;
  so.uri = base + "?sslmode=verify-full&sslrootcert=" + (pki / "server.crt").string();
  std::string err;
  auto s = open_store(so, err);
  ASSERT_TRUE(s) << err;
  RunRecord r = record("over-tls");
  int code = 0;
  EXPECT_TRUE(s->insert(r, err, code)) << err;
  // The session is encrypted (asked on a connection of the same URI).
  PGconn* c = PQconnectdb(so.uri.c_str());
  ASSERT_EQ(PQstatus(c), CONNECTION_OK) << PQerrorMessage(c);
  EXPECT_EQ(PQsslInUse(c), 1);
  PQfinish(c);
  // The wrong CA: refused, and the reason is the certificate.
  so.uri = base + "?sslmode=verify-full&sslrootcert=" + (pki / "other.crt").string();
  EXPECT_FALSE(open_store(so, err));
  EXPECT_NE(err.find("certificate"), std::string::npos) << err;
  s.reset();
  tls.stop();
  fs::remove_all(pki);
}

TEST_F(PostgresOnly, AValueTheDatabaseRefusesIsInvalidDataNotUnavailable) {
  std::string err;
  auto s = open(err);
  ASSERT_TRUE(s) << err;
  RunRecord r = record("nul");
  r.scenario_name = std::string("a\0b", 3);  // text refuses NUL: SQLSTATE 22021
  int code = 0;
  EXPECT_FALSE(s->insert(r, err, code));
  EXPECT_EQ(code, kStoreInvalidData) << err;
  EXPECT_NE(err.find("22021"), std::string::npos) << err;
  RunRecord ok = record("fine");
  EXPECT_TRUE(s->insert(ok, err, code)) << err;  // the session is still usable
}

TEST_F(PostgresOnly, AStatementPastItsTimeoutFailsAsBusyNotAsAHang) {
  std::string err;
  auto s = open(err, /*statement_timeout_ms=*/300);
  ASSERT_TRUE(s) << err;
  // Another session holds the runs table locked: the insert waits, then its statement_timeout ends it.
  PGconn* locker = PQconnectdb(uri_.c_str());
  ASSERT_EQ(PQstatus(locker), CONNECTION_OK) << PQerrorMessage(locker);
  PQclear(PQexec(locker, "BEGIN"));
  PGresult* l = PQexec(locker, "LOCK TABLE runs IN ACCESS EXCLUSIVE MODE");
  ASSERT_EQ(PQresultStatus(l), PGRES_COMMAND_OK) << PQerrorMessage(locker);
  PQclear(l);
  RunRecord r = record("blocked");
  int code = 0;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(s->insert(r, err, code));
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(code, kStoreBusy) << err;
  EXPECT_NE(err.find("57014"), std::string::npos) << err;  // query_canceled: the statement timeout
  EXPECT_GE(waited, 0.25);
  EXPECT_LT(waited, 3.0);
  PQclear(PQexec(locker, "ROLLBACK"));
  PQfinish(locker);
  EXPECT_TRUE(s->insert(r, err, code)) << err;  // the same session goes on
}

TEST_F(PostgresOnly, ARestartFailsCallsAsUnavailableAndTheyRecoverAfter) {
  std::string err;
  auto s = open(err);
  ASSERT_TRUE(s) << err;
  RunRecord before = record("before");
  int code = 0;
  ASSERT_TRUE(s->insert(before, err, code)) << err;
  std::optional<Claim> c;
  ASSERT_EQ(s->claim("a", 60s, c), Store::Result::kOk);
  ASSERT_TRUE(c);
  // Several pooled connections, idle when the server goes away.
  std::vector<std::thread> ts;
  for (int i = 0; i < 4; ++i) ts.emplace_back([&] { s->get("before"); });
  for (auto& t : ts) t.join();
  cluster().stop();
  RunRecord during = record("during");
  EXPECT_FALSE(s->insert(during, err, code));
  EXPECT_EQ(code, kStoreUnavailable) << err;
  EXPECT_FALSE(s->get("before"));
  EXPECT_EQ(s->last_code(), kStoreUnavailable);
  std::optional<Claim> none;
  EXPECT_EQ(s->claim("a", 60s, none), Store::Result::kUnavailable);
  Lease l = c->lease;
  EXPECT_EQ(s->renew(l, 60s), Store::Result::kUnavailable);
  EXPECT_EQ(s->append_chunk(l, 0, "x"), Store::Result::kUnavailable);
  std::string detail;
  EXPECT_FALSE(s->ping(detail));
  EXPECT_NE(detail.find("unavailable"), std::string::npos) << detail;
  ASSERT_TRUE(cluster().start(err)) << err;
  // Back: the next calls reconnect; what was committed before is there, the lease still holds.
  EXPECT_TRUE(s->ping(detail)) << detail;
  ASSERT_TRUE(s->insert(during, err, code)) << err;
  EXPECT_EQ(s->get("before")->state, RunStateCode::kRunning);
  EXPECT_EQ(s->renew(l, 60s), Store::Result::kOk);
  EXPECT_EQ(s->finish(l, RunStateCode::kDone, 1, "s", "", 1, 0, "last"), Store::Result::kOk);
  EXPECT_EQ(trajectory_of(*s, "before"), "last");
  EXPECT_EQ(s->list(0, 0, 10).size(), 2u);
}

}  // namespace
