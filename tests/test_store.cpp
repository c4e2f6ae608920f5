// The run store on its own: group commit under concurrency, the trajectory
// file, the migration from the one-file layout, background checkpoints, and
// the latency histogram the server reports itself with.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <random>
#include <set>
#include <thread>

#include "server/latency.h"
#include "server/store.h"
#include "tests/store_util.h"

using namespace capture::server;
using capture::server::store_test::record;
using capture::server::store_test::trajectory_of;
namespace fs = std::filesystem;

namespace {

std::string temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("capture_store_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d.string();
}



/// Runs one SQL query on a file opened on its own, returning the first column of each row.
std::vector<std::string> query(const std::string& file, const std::string& sql) {
  sqlite3* db = nullptr;
  std::vector<std::string> out;
  if (sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr);
    while (st && sqlite3_step(st) == SQLITE_ROW) {
      const auto* t = sqlite3_column_text(st, 0);
      out.emplace_back(t ? reinterpret_cast<const char*>(t) : "");
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return out;
}

}  // namespace

TEST(Store, ConcurrentInsertsAreAllCommittedOnceWithDistinctSequenceNumbers) {
  const std::string dir = temp_dir("group");
  constexpr int kThreads = 16, kEach = 40;
  std::vector<std::int64_t> seqs(kThreads * kEach, -1);
  {
    std::string err;
    auto s = Store::open(dir, Store::Sync::kNormal, err);
    ASSERT_TRUE(s) << err;
    s->set_commit_delay_for_test(std::chrono::milliseconds(2));  // writers pile up behind each batch
    std::vector<std::thread> ts;
    std::atomic<int> failures{0};
    for (int t = 0; t < kThreads; ++t)
      ts.emplace_back([&, t] {
        for (int k = 0; k < kEach; ++k) {
          RunRecord r = record("r" + std::to_string(t) + "_" + std::to_string(k));
          std::string e;
          int code = 0;
          if (!s->insert(r, e, code)) ++failures;
          seqs[static_cast<std::size_t>(t * kEach + k)] = r.seq;
        }
      });
    for (auto& t : ts) t.join();
    EXPECT_EQ(failures.load(), 0);
    EXPECT_GT(s->max_batch(), 1);  // the group-commit path ran, not only single autocommits
  }
  std::set<std::int64_t> distinct(seqs.begin(), seqs.end());
  EXPECT_EQ(distinct.size(), seqs.size());
  EXPECT_EQ(*distinct.begin(), 1);  // AUTOINCREMENT from 1, no gaps: nothing rolled back
  EXPECT_EQ(*distinct.rbegin(), kThreads * kEach);
  // Durable: a fresh open sees every one of them.
  std::string err;
  auto again = Store::open(dir, Store::Sync::kNormal, err);
  ASSERT_TRUE(again) << err;
  EXPECT_EQ(again->list(0, 0, 10000).size(), static_cast<std::size_t>(kThreads * kEach));
  again.reset();
  fs::remove_all(dir);
}

TEST(Store, ADuplicateRequestIdFailsAloneInsideABatch) {
  const std::string dir = temp_dir("dup");
  std::string err;
  auto s = Store::open(dir, Store::Sync::kNormal, err);
  ASSERT_TRUE(s) << err;
  // Many threads race; pairs share a request id, so one of each pair must fail
  // with a constraint error while every other insert (batched with it) commits.
  s->set_commit_delay_for_test(std::chrono::milliseconds(20));  // the rest queue behind the first batch
  constexpr int kPairs = 24;
  std::atomic<int> ok{0}, constraint{0}, other{0};
  std::vector<std::thread> ts;
  for (int t = 0; t < 2 * kPairs; ++t)
    ts.emplace_back([&, t] {
      RunRecord r = record("d" + std::to_string(t), "req-" + std::to_string(t / 2));
      std::string e;
      int code = 0;
      if (s->insert(r, e, code)) ++ok;
      else if (code == SQLITE_CONSTRAINT) ++constraint;
      else ++other;
    });
  for (auto& t : ts) t.join();
  EXPECT_GT(s->max_batch(), 2);  // duplicates met inside one transaction, in savepoints
  EXPECT_EQ(ok.load(), kPairs);
  EXPECT_EQ(constraint.load(), kPairs);
  EXPECT_EQ(other.load(), 0);
  for (int p = 0; p < kPairs; ++p) EXPECT_TRUE(s->find_by_request_id("local", "req-" + std::to_string(p))) << p;
  s.reset();
  fs::remove_all(dir);
}

TEST(Store, TrajectoriesLiveInTheirOwnFileAndSurviveReopening) {
  const std::string dir = temp_dir("traj");
  std::string expected;
  {
    std::string err;
    auto s = Store::open(dir, Store::Sync::kNormal, err);
    ASSERT_TRUE(s) << err;
    RunRecord r = record("t1");
    int code = 0;
    ASSERT_TRUE(s->insert(r, err, code)) << err;
    ASSERT_TRUE(s->mark_running("t1", 2, 1));
    const std::string c0 = "t,x\n0,1\n", c1 = "1,2\n", c2 = "2,3\n";
    ASSERT_TRUE(s->append_chunk("t1", 0, c0));
    ASSERT_TRUE(s->append_chunk("t1", 1, c1));
    ASSERT_TRUE(s->finish("t1", RunStateCode::kDone, 3, "summary", "", 2.0, 2, c2));
    expected = c0 + c1 + c2;
    EXPECT_EQ(trajectory_of(*s, "t1"), expected);
  }
  EXPECT_TRUE(fs::exists(fs::path(dir) / "trajectories.db"));
  EXPECT_TRUE(query((fs::path(dir) / "capture.db").string(),
                    "SELECT name FROM sqlite_master WHERE type = 'table' AND name = 'chunks'")
                  .empty());
  std::string err;
  auto s = Store::open(dir, Store::Sync::kNormal, err);
  ASSERT_TRUE(s) << err;
  auto r = s->get("t1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, RunStateCode::kDone);
  EXPECT_EQ(r->summary, "summary");
  EXPECT_EQ(trajectory_of(*s, "t1"), expected);
  // Re-queueing removes the partial trajectory with the state change.
  RunRecord q = record("t2");
  int code = 0;
  ASSERT_TRUE(s->insert(q, err, code));
  ASSERT_TRUE(s->mark_running("t2", 2, 1));
  ASSERT_TRUE(s->append_chunk("t2", 0, "partial"));
  ASSERT_TRUE(s->requeue("t2"));
  EXPECT_EQ(s->get("t2")->state, RunStateCode::kQueued);
  EXPECT_FALSE(s->read_chunks("t2", [](const std::string&) { return true; }));
  // An ended run is not re-queued, and keeps its trajectory.
  EXPECT_FALSE(s->requeue("t1"));
  EXPECT_EQ(s->get("t1")->state, RunStateCode::kDone);
  EXPECT_EQ(trajectory_of(*s, "t1"), expected);
  std::string detail;
  EXPECT_TRUE(s->integrity_check(detail)) << detail;
  s.reset();
  fs::remove_all(dir);
}

TEST(Store, StoresFromTheOneFileLayoutAreMigrated) {
  const std::string dir = temp_dir("migrate");
  fs::create_directories(dir);
  const std::string main_db = (fs::path(dir) / "capture.db").string();
  {
    // The layout before the split (and before runs had owners).
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(main_db.c_str(), &db), SQLITE_OK);
    const char* sql = R"(
      PRAGMA journal_mode=WAL;
      CREATE TABLE runs (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, request_id TEXT,
        state INTEGER NOT NULL, scenario BLOB NOT NULL, scenario_name TEXT NOT NULL DEFAULT '',
        create_time_ns INTEGER NOT NULL, start_time_ns INTEGER NOT NULL DEFAULT 0, end_time_ns INTEGER NOT NULL DEFAULT 0,
        failure TEXT NOT NULL DEFAULT '', summary BLOB NOT NULL DEFAULT x'', attempts INTEGER NOT NULL DEFAULT 0,
        sim_time REAL NOT NULL DEFAULT 0);
      CREATE TABLE chunks (run_id TEXT NOT NULL, idx INTEGER NOT NULL, csv BLOB NOT NULL, PRIMARY KEY (run_id, idx)) WITHOUT ROWID;
      INSERT INTO runs (id, state, scenario, create_time_ns) VALUES ('old', 3, x'00', 5);
      INSERT INTO chunks VALUES ('old', 0, 'header;1;'), ('old', 1, '2;');
    )";
    ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  {
    std::string err;
    auto s = Store::open(dir, Store::Sync::kNormal, err);
    ASSERT_TRUE(s) << err;
    auto r = s->get("old");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->state, RunStateCode::kDone);
    EXPECT_EQ(r->owner, "");
    EXPECT_EQ(trajectory_of(*s, "old"), "header;1;2;");
  }
  EXPECT_TRUE(query(main_db, "SELECT name FROM sqlite_master WHERE type = 'table' AND name = 'chunks'").empty());
  // Opening again (nothing left to migrate) keeps the trajectory.
  std::string err;
  auto s = Store::open(dir, Store::Sync::kNormal, err);
  ASSERT_TRUE(s) << err;
  EXPECT_EQ(trajectory_of(*s, "old"), "header;1;2;");
  s.reset();
  fs::remove_all(dir);
}

TEST(Store, LargeTrajectoryWritesAreCheckpointedInTheBackground) {
  const std::string dir = temp_dir("ckpt");
  std::string err;
  auto s = Store::open(dir, Store::Sync::kNormal, err);
  ASSERT_TRUE(s) << err;
  RunRecord r = record("big");
  int code = 0;
  ASSERT_TRUE(s->insert(r, err, code));
  const std::string chunk(256 * 1024, 'x');  // 64 pages each: 1000 pages after ~16 chunks
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(s->append_chunk("big", i, chunk));
  for (int w = 0; w < 500 && s->checkpoints() == 0; ++w) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_GT(s->checkpoints(), 0);
  // The WAL was folded back without blocking the writer: reads still see everything.
  std::size_t bytes = 0;
  int chunks = 0;
  s->read_chunks("big", [&](const std::string& c) {
    bytes += c.size();
    ++chunks;
    return true;
  });
  EXPECT_EQ(chunks, 40);
  EXPECT_EQ(bytes, 40 * chunk.size());
  // The frames went back into trajectories.db itself (the file grew past a
  // checkpoint's worth), not into capture.db.
  EXPECT_GT(fs::file_size(fs::path(dir) / "trajectories.db"), 1000u * 4096u);
  EXPECT_LT(fs::file_size(fs::path(dir) / "capture.db"), 1000u * 4096u);
  s.reset();
  fs::remove_all(dir);
}

TEST(LatencyHistogram, QuantilesBoundTheExactOnesWithinOneBucket) {
  LatencyHistogram h;
  EXPECT_EQ(h.quantile(0.99), 0.0);
  std::mt19937 rng(7);
  std::lognormal_distribution<double> d(std::log(300e-6), 1.0);  // ~0.3 ms median, long tail
  std::vector<double> xs(20000);
  for (double& x : xs) {
    x = d(rng);
    h.record(x);
  }
  std::sort(xs.begin(), xs.end());
  EXPECT_EQ(h.count(), xs.size());
  EXPECT_DOUBLE_EQ(h.max(), xs.back());
  for (double q : {0.5, 0.9, 0.99, 0.999}) {
    const double exact = xs[static_cast<std::size_t>(std::ceil(q * xs.size())) - 1];
    const double est = h.quantile(q);
    EXPECT_GE(est, exact) << q;
    EXPECT_LE(est, exact * LatencyHistogram::kGrowth * (1 + 1e-12)) << q;
  }
}
