// Tenants: bearer tokens (--auth-tokens), isolation of jobs, assets and request ids, the token
// file's reload, and the per-tenant limits of the worker pool.

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "server/sha256.h"
#include "server/tenant_auth.h"
#include "server/worker_pool.h"
#include "tests/server/test_server.h"
#include "tryon/v1/tryon.grpc.pb.h"

namespace tryon::testing {
namespace {

using ::testing::HasSubstr;

TEST(TokenTableTest, ParsesTenantsAndRefusesBadLinesNamingThem) {
  const std::string a = server::Sha256Hex("alpha"), b = server::Sha256Hex("beta");
  auto table = server::TokenTable::Parse(
      "# tenants of the test\n\nshop-a " + a + "   # rotated in December\nshop.b\t" + b + "\n",
      "tokens");
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_EQ(table->size(), 2u);
  ASSERT_NE(table->TenantOf("alpha"), nullptr);
  EXPECT_EQ(*table->TenantOf("alpha"), "shop-a");
  EXPECT_EQ(*table->TenantOf("beta"), "shop.b");
  EXPECT_EQ(table->TenantOf("gamma"), nullptr);
  EXPECT_EQ(table->TenantOf(a), nullptr);  // the hash itself is not a token
  for (const auto& [text, why] : std::vector<std::pair<std::string, std::string>>{
           {"shop-a\n", "expected"},
           {"shop/a " + a + "\n", "a tenant is"},
           {"shop-a 1234\n", "64 hex digits"},
           {"shop-a " + a + "\nshop-b " + a + "\n", "listed twice"},
           {"# nothing\n", "no tokens"}}) {
    auto bad = server::TokenTable::Parse(text, "tokens");
    EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument) << text;
    EXPECT_THAT(std::string(bad.status().message()), HasSubstr(why)) << text;
  }
  auto line = server::TokenTable::Parse("a " + a + "\nb zz\n", "tokens");
  EXPECT_THAT(std::string(line.status().message()), HasSubstr("tokens:2:"));
}

// A server with two tenants (and later a third), on a token file in a temporary folder.
class TenantServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("tryon-tenant-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    WriteTokens({{"shop-a", "alpha-token"}, {"shop-b", "beta-token"}});
    server::ServerConfig config = TestConfig();
    config.auth_tokens = (dir_ / "tokens").string();
    server_ = std::make_unique<TestServer>(config);
    ASSERT_TRUE(server_->start_status().ok()) << server_->start_status();
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }

  void WriteTokens(const std::map<std::string, std::string>& tokens) {
    std::ofstream out(dir_ / "tokens", std::ios::trunc);
    for (const auto& [tenant, token] : tokens)
      out << tenant << " " << server::Sha256Hex(token) << "\n";
  }

  client::TryonClient As(const std::string& token) {
    client::ConnectionOptions options;
    options.token = token;
    return server_->Client(options, std::chrono::seconds(30));
  }

  static v1::JobRequest SmallJob() {
    const mesh::TriMesh tube = geometry::MakeTube(8, 6, 50, 400);
    return TransferRequest(tube, tube, tube);
  }

  std::filesystem::path dir_;
  std::unique_ptr<TestServer> server_;
};

TEST_F(TenantServerTest, CallsWithoutAValidTokenAreUnauthenticated) {
  v1::SubmitResponse submitted;
  for (const std::string token : {"", "wrong-token", "alpha-token "}) {
    grpc::Status status = As(token).Submit(SmallJob(), &submitted);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << "'" << token << "'";
  }
  EXPECT_THAT(As("").Submit(SmallJob(), &submitted).error_message(), HasSubstr("--token-file"));
  v1::JobStatus job;
  EXPECT_EQ(As("").Get("j000001-00000000", false, &job).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  v1::AssetRef ref;
  EXPECT_EQ(As("nope").PutAsset("bytes", &ref).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  v1::PredictResponse predicted;
  EXPECT_EQ(As("").Predict(v1::PredictRequest(), &predicted).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(As("").Run(SmallJob(), [](const v1::JobEvent&) {}).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  // Health stays open for probes.
  grpc::ClientContext context;
  grpc::health::v1::HealthCheckRequest request;
  grpc::health::v1::HealthCheckResponse response;
  client::ConnectionOptions plain;
  plain.server = server_->address();
  auto stub = grpc::health::v1::Health::NewStub(client::MakeChannel(plain));
  ASSERT_TRUE(stub->Check(&context, request, &response).ok());
  EXPECT_EQ(response.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  // A valid token is let in; the refusals are counted by method and code (no tenant, no token).
  EXPECT_TRUE(As("alpha-token").Submit(SmallJob(), &submitted).ok());
  EXPECT_THAT(server_->server().metrics().Scrape(),
              HasSubstr("tryon_rpc_rejected_total{code=\"UNAUTHENTICATED\",method=\"Submit\"} 4"));
}

// Another tenant's job answers exactly as an unknown one; its assets are not there; request ids
// are each tenant's own.
TEST_F(TenantServerTest, TenantsSeeOnlyTheirOwnJobsAssetsAndRequestIds) {
  auto a = As("alpha-token");
  auto b = As("beta-token");
  v1::SubmitResponse submitted;
  ASSERT_TRUE(a.Submit(SmallJob(), &submitted).ok());
  const std::string id = submitted.job_id();
  v1::JobStatus job;
  grpc::Status own = a.Get(id, true, &job);
  EXPECT_TRUE(own.ok()) << own.error_message();
  grpc::Status other = b.Get(id, true, &job);
  EXPECT_EQ(other.error_code(), grpc::StatusCode::NOT_FOUND);
  std::string unknown_id = id;
  unknown_id.back() = unknown_id.back() == '0' ? '1' : '0';
  grpc::Status unknown = b.Get(unknown_id, true, &job);
  EXPECT_EQ(unknown.error_code(), grpc::StatusCode::NOT_FOUND);
  // The same words, the id aside: nothing tells "someone else's" from "no such job".
  std::string other_text = other.error_message(), unknown_text = unknown.error_message();
  other_text.replace(other_text.find(id), id.size(), "ID");
  unknown_text.replace(unknown_text.find(unknown_id), unknown_id.size(), "ID");
  EXPECT_EQ(other_text, unknown_text);
  v1::CancelResponse cancelled;
  EXPECT_EQ(b.Cancel(id, &cancelled).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(b.Watch(id, [](const v1::JobEvent&) {}).error_code(), grpc::StatusCode::NOT_FOUND);

  // Assets: tenant A's upload is unknown to B, whose own upload of the same bytes works.
  const v1::JobRequest inline_job = SmallJob();
  const std::string bytes = inline_job.transfer().target().draco();
  v1::AssetRef ref;
  ASSERT_TRUE(a.PutAsset(bytes, &ref).ok());
  v1::JobRequest by_asset = inline_job;
  by_asset.mutable_transfer()->mutable_target()->set_asset_sha256(ref.sha256());
  grpc::Status b_asset = b.Submit(by_asset, &submitted);
  EXPECT_EQ(b_asset.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(b_asset.error_message(), HasSubstr("never uploaded"));
  EXPECT_TRUE(a.Submit(by_asset, &submitted).ok());
  ASSERT_TRUE(a.Watch(submitted.job_id(), [](const v1::JobEvent&) {}).ok());
  // Finished jobs are counted per tenant too (the tenants are the token file's: bounded).
  EXPECT_THAT(
      server_->server().metrics().Scrape(),
      HasSubstr("tryon_tenant_jobs_total{code=\"OK\",tenant=\"shop-a\",type=\"transfer\"}"));
  ASSERT_TRUE(b.PutAsset(bytes, &ref).ok());
  EXPECT_TRUE(b.Submit(by_asset, &submitted).ok());

  // The same request_id from two tenants with different requests: two jobs, no ALREADY_EXISTS.
  v1::JobRequest first = SmallJob(), second = SmallJob();
  first.set_request_id("order-42");
  second.set_request_id("order-42");
  second.set_client_tag("another request");
  v1::SubmitResponse from_a, from_b, again;
  ASSERT_TRUE(a.Submit(first, &from_a).ok());
  ASSERT_TRUE(b.Submit(second, &from_b).ok());
  EXPECT_NE(from_a.job_id(), from_b.job_id());
  EXPECT_FALSE(from_b.existing());
  ASSERT_TRUE(a.Submit(first, &again).ok());  // A's own retry still finds A's job
  EXPECT_TRUE(again.existing());
  EXPECT_EQ(again.job_id(), from_a.job_id());
}

// The token file is read again when it changes: a new tenant's token works within about a
// second, a removed one stops working, and a broken file keeps the last good table.
TEST_F(TenantServerTest, TheTokenFileIsReloadedWhenItChanges) {
  v1::SubmitResponse submitted;
  ASSERT_TRUE(As("alpha-token").Submit(SmallJob(), &submitted).ok());
  EXPECT_EQ(As("gamma-token").Submit(SmallJob(), &submitted).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  WriteTokens({{"shop-b", "beta-token"}, {"shop-c", "gamma-token"}});
  auto until = [&](const std::string& token, grpc::StatusCode code) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (std::chrono::steady_clock::now() < deadline) {
      if (As(token).Submit(SmallJob(), &submitted).error_code() == code) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  };
  EXPECT_TRUE(until("gamma-token", grpc::StatusCode::OK));
  EXPECT_TRUE(until("alpha-token", grpc::StatusCode::UNAUTHENTICATED));
  {
    std::ofstream out(dir_ / "tokens", std::ios::trunc);
    out << "this line is not a token line at all\n";
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  EXPECT_TRUE(As("gamma-token").Submit(SmallJob(), &submitted).ok());  // the last good table
  EXPECT_TRUE(As("beta-token").Submit(SmallJob(), &submitted).ok());
}

TEST(TenantStartTest, ABadTokenFileStopsTheServerAtStart) {
  server::ServerConfig config = TestConfig();
  config.auth_tokens = "/nonexistent/tokens";
  TestServer missing(config);
  EXPECT_EQ(missing.start_status().code(), absl::StatusCode::kNotFound);
  const std::string path =
      std::filesystem::temp_directory_path() / ("tryon-bad-tokens-" + std::to_string(::getpid()));
  std::ofstream(path) << "shop-a not-a-hash\n";
  config.auth_tokens = path;
  TestServer malformed(config);
  EXPECT_EQ(malformed.start_status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(malformed.start_status().message()), HasSubstr(":1:"));
  std::filesystem::remove(path);
}

// The pool's per-tenant limits, with jobs that run until the test lets them finish.
class TenantPoolTest : public ::testing::Test {
 protected:
  std::shared_ptr<server::Job> NewJob(const std::string& tenant) {
    return std::make_shared<server::Job>("j" + std::to_string(next_++), "test", v1::JobRequest(),
                                         server::Job::Clock::now() + std::chrono::hours(1), tenant);
  }
  void Run(const std::shared_ptr<server::Job>& job) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      started_.push_back(job->id());
    }
    release_.wait();
    job->Finish(grpc::Status::OK, v1::JobResult());
  }
  std::vector<std::string> Started() {
    std::lock_guard<std::mutex> lock(mu_);
    return started_;
  }
  bool WaitStarted(size_t n) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (Started().size() < n && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return Started().size() >= n;
  }

  int next_ = 0;
  std::mutex mu_;
  std::vector<std::string> started_;
  std::promise<void> release_promise_;
  std::shared_future<void> release_ = release_promise_.get_future().share();
};

TEST_F(TenantPoolTest, ATenantAtItsRunningLimitWaitsWhileAnotherRuns) {
  server::WorkerPool pool(2, 16, [this](const auto& job) { Run(job); }, {0, 1});
  auto a1 = NewJob("a"), a2 = NewJob("a"), b1 = NewJob("b");
  for (const auto& job : {a1, a2, b1}) ASSERT_TRUE(pool.TrySubmit(job, [](int) {}).ok());
  // Two workers: a1 runs, a2 must wait for a1 (tenant a runs one at a time), so b1 takes the
  // second worker although it was queued after a2.
  ASSERT_TRUE(WaitStarted(2));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(Started(), (std::vector<std::string>{a1->id(), b1->id()}));
  release_promise_.set_value();
  ASSERT_TRUE(WaitStarted(3));
  EXPECT_EQ(Started()[2], a2->id());
  EXPECT_TRUE(pool.WaitIdle(std::chrono::steady_clock::now() + std::chrono::seconds(5)));
  pool.Join();
}

TEST_F(TenantPoolTest, ATenantAtItsQueuedLimitIsRefusedAlone) {
  server::WorkerPool pool(1, 16, [this](const auto& job) { Run(job); }, {2, 0});
  ASSERT_TRUE(pool.TrySubmit(NewJob("a"), [](int) {}).ok());  // runs
  ASSERT_TRUE(WaitStarted(1));
  ASSERT_TRUE(pool.TrySubmit(NewJob("a"), [](int) {}).ok());  // queued 1
  ASSERT_TRUE(pool.TrySubmit(NewJob("a"), [](int) {}).ok());  // queued 2
  grpc::Status refused = pool.TrySubmit(NewJob("a"), [](int) {});
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(refused.error_message(), HasSubstr("--tenant-max-queued"));
  EXPECT_TRUE(pool.TrySubmit(NewJob("b"), [](int) {}).ok());  // another tenant is not held up
  release_promise_.set_value();
  EXPECT_TRUE(pool.WaitIdle(std::chrono::steady_clock::now() + std::chrono::seconds(5)));
  pool.Join();
}

}  // namespace
}  // namespace tryon::testing
