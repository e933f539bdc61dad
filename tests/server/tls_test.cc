// TLS on the gRPC port: a real server and real clients on loopback, with certificates made here by
// Debian's openssl command line (skipped when it is missing). Covers TLS, mutual TLS, mismatched
// clients failing fast with a hint, start-up validation and certificate rotation.

#include <stdlib.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "server/tls_credentials.h"
#include "tests/server/test_server.h"

namespace tryon::testing {
namespace {

using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

// Certificates for one test in a temp dir: CAs, server certificates for 127.0.0.1 and localhost
// (subjectAltName), client certificates. Each NAME has NAME.crt and NAME.key.
class Certificates {
 public:
  Certificates() {
    std::string pattern = (fs::temp_directory_path() / "tryon-tls-XXXXXX").string();
    dir_ = mkdtemp(pattern.data());
  }
  ~Certificates() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  static bool OpensslAvailable() { return std::system("openssl version >/dev/null 2>&1") == 0; }

  void MakeCa(const std::string& name) {
    Run("openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 2 -subj "
        "'/CN=tryon test " +
        name +
        "' -addext basicConstraints=critical,CA:TRUE -addext "
        "keyUsage=critical,keyCertSign,cRLSign -keyout " +
        Key(name) + " -out " + Crt(name));
  }

  // A certificate for `name` signed by the CA `ca`, with the given serial: a server certificate
  // for 127.0.0.1/localhost, or a client one.
  void Issue(const std::string& name, const std::string& ca, int serial, bool server) {
    const std::string ext = Path(name + ".ext");
    std::ofstream(ext) << (server ? "subjectAltName=IP:127.0.0.1,DNS:localhost\n"
                                    "extendedKeyUsage=serverAuth\n"
                                  : "extendedKeyUsage=clientAuth\n")
                       << "basicConstraints=CA:FALSE\n";
    Run("openssl req -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -subj '/CN=" +
        name + "' -keyout " + Key(name) + " -out " + Path(name + ".csr"));
    Run("openssl x509 -req -days 2 -in " + Path(name + ".csr") + " -CA " + Crt(ca) + " -CAkey " +
        Key(ca) + " -set_serial " + std::to_string(serial) + " -extfile " + ext + " -out " +
        Crt(name));
  }

  std::string Path(const std::string& file) const { return (fs::path(dir_) / file).string(); }
  std::string Crt(const std::string& name) const { return Path(name + ".crt"); }
  std::string Key(const std::string& name) const { return Path(name + ".key"); }

  // Replaces `to` by a copy of `from` in one rename, as a secret update does.
  void Replace(const std::string& from, const std::string& to) const {
    const std::string staged = to + ".new";
    fs::copy_file(from, staged, fs::copy_options::overwrite_existing);
    fs::rename(staged, to);
  }

 private:
  void Run(const std::string& command) {
    const int rc = std::system((command + " >" + Path("openssl.log") + " 2>&1").c_str());
    ASSERT_EQ(rc, 0) << command;
  }

  std::string dir_;
};

#define SKIP_WITHOUT_OPENSSL()                                                         \
  if (!Certificates::OpensslAvailable()) {                                             \
    GTEST_SKIP() << "openssl (the command) is not installed: scripts/install-deps.sh " \
                    "installs it";                                                     \
  }

server::ServerConfig TlsConfig(const Certificates& certs, const std::string& server_cert,
                               const std::string& client_ca = "") {
  server::ServerConfig config = TestConfig();
  config.tls.cert = certs.Crt(server_cert);
  config.tls.key = certs.Key(server_cert);
  if (!client_ca.empty()) config.tls.client_ca = certs.Crt(client_ca);
  config.tls.reload_seconds = 1;
  return config;
}

// Client options trusting the CA `ca`, with a client certificate `client` if given.
client::ConnectionOptions TlsClient(const Certificates& certs, const std::string& ca,
                                    const std::string& client = "") {
  client::ConnectionOptions options;
  options.tls.ca_file = certs.Crt(ca);
  if (!client.empty()) {
    options.tls.cert_file = certs.Crt(client);
    options.tls.key_file = certs.Key(client);
  }
  EXPECT_TRUE(client::LoadTlsFiles(&options.tls).ok());
  return options;
}

// One call that reaches the service: NOT_FOUND for the unknown job means the transport worked.
grpc::Status Reach(client::TryonClient& client) {
  v1::JobStatus status;
  return client.Get("j000000-00000000", true, &status);
}

// A new connection each call: gRPC shares connections between channels with equal arguments.
int FreshChannel() {
  static int next = 1000;
  return ++next;
}

TEST(TlsTest, TransferJobOverTls) {
  SKIP_WITHOUT_OPENSSL();
  Certificates certs;
  certs.MakeCa("ca");
  certs.Issue("server", "ca", 1, true);
  TestServer server(TlsConfig(certs, "server"));
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();

  auto client = server.Client(TlsClient(certs, "ca"), std::chrono::seconds(60));
  const mesh::TriMesh source = geometry::MakeTube(16, 12, 50, 400);
  mesh::TriMesh deformed = source;
  deformed.positions *= 1.1;
  std::vector<v1::JobEvent> events;
  const grpc::Status status =
      client.Run(TransferRequest(source, deformed, source),
                 [&](const v1::JobEvent& event) { events.push_back(event); });
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_FALSE(events.empty());
  ASSERT_TRUE(events.back().has_result());
  EXPECT_EQ(events.back().result().meshes_size(), 1);
}

TEST(TlsTest, ServerNameOverrideAcceptsACertificateForAnotherName) {
  SKIP_WITHOUT_OPENSSL();
  Certificates certs;
  certs.MakeCa("ca");
  certs.Issue("server", "ca", 1, true);
  TestServer server(TlsConfig(certs, "server"));
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  client::ConnectionOptions options = TlsClient(certs, "ca");
  options.tls.server_name = "localhost";  // the certificate names 127.0.0.1 and localhost
  auto client = server.Client(options, std::chrono::seconds(10));
  EXPECT_EQ(Reach(client).error_code(), grpc::StatusCode::NOT_FOUND);
  options.tls.server_name = "tryon.example";  // a name the certificate does not carry
  auto wrong = server.Client(options, std::chrono::seconds(10), FreshChannel());
  EXPECT_EQ(Reach(wrong).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST(TlsTest, PlaintextClientToTheTlsPortFailsFastWithAHint) {
  SKIP_WITHOUT_OPENSSL();
  Certificates certs;
  certs.MakeCa("ca");
  certs.Issue("server", "ca", 1, true);
  TestServer server(TlsConfig(certs, "server"));
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  auto client = server.Client(client::ConnectionOptions{}, std::chrono::seconds(20));
  const auto start = Clock::now();
  const grpc::Status status = Reach(client);
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(10)) << "the call waited for its deadline";
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
  EXPECT_THAT(client::TransportHint(status, client::TlsOptions{}), HasSubstr("try --tls / --ca"))
      << status.error_message();
}

TEST(TlsTest, TlsClientToAPlaintextServerFailsFastWithAHint) {
  SKIP_WITHOUT_OPENSSL();
  Certificates certs;
  certs.MakeCa("ca");
  TestServer server;
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  const client::ConnectionOptions options = TlsClient(certs, "ca");
  auto client = server.Client(options, std::chrono::seconds(20));
  const auto start = Clock::now();
  const grpc::Status status = Reach(client);
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(10)) << "the call waited for its deadline";
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
  EXPECT_THAT(client::TransportHint(status, options.tls), HasSubstr("is the server using TLS?"))
      << status.error_message();
}

TEST(TlsTest, AServerCertificateFromAnotherCaIsRefused) {
  SKIP_WITHOUT_OPENSSL();
  Certificates certs;
  certs.MakeCa("ca");
  certs.MakeCa("other_ca");
  certs.Issue("server", "ca", 1, true);
  TestServer server(TlsConfig(certs, "server"));
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  auto client = server.Client(TlsClient(certs, "other_ca"), std::chrono::seconds(10));
  EXPECT_EQ(Reach(client).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST(TlsTest, MutualTlsRequiresAClientCertificateFromTheClientCa) {
  SKIP_WITHOUT_OPENSSL();
  Certificates certs;
  certs.MakeCa("ca");
  certs.MakeCa("other_ca");
  certs.Issue("server", "ca", 1, true);
  certs.Issue("client", "ca", 2, false);
  certs.Issue("stranger", "other_ca", 3, false);
  TestServer server(TlsConfig(certs, "server", /*client_ca=*/"ca"));
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();

  auto anonymous = server.Client(TlsClient(certs, "ca"), std::chrono::seconds(10));
  const grpc::Status refused = Reach(anonymous);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::UNAVAILABLE) << refused.error_message();
  auto stranger =
      server.Client(TlsClient(certs, "ca", "stranger"), std::chrono::seconds(10), FreshChannel());
  const grpc::Status other_ca = Reach(stranger);
  EXPECT_EQ(other_ca.error_code(), grpc::StatusCode::UNAVAILABLE) << other_ca.error_message();
  auto known =
      server.Client(TlsClient(certs, "ca", "client"), std::chrono::seconds(10), FreshChannel());
  const grpc::Status accepted = Reach(known);
  EXPECT_EQ(accepted.error_code(), grpc::StatusCode::NOT_FOUND) << accepted.error_message();
}

TEST(TlsTest, RotatedCertificateReachesNewConnectionsAndOpenOnesStayUp) {
  SKIP_WITHOUT_OPENSSL();
  Certificates certs;
  certs.MakeCa("old_ca");
  certs.MakeCa("new_ca");
  certs.Issue("old", "old_ca", 10, true);
  certs.Issue("new", "new_ca", 11, true);
  certs.Replace(certs.Crt("old"), certs.Path("served.crt"));
  certs.Replace(certs.Key("old"), certs.Path("served.key"));
  server::ServerConfig config = TestConfig();
  config.tls.cert = certs.Path("served.crt");
  config.tls.key = certs.Path("served.key");
  config.tls.reload_seconds = 1;
  TestServer server(config);
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  EXPECT_THAT(server.server().TransportLog().back(), HasSubstr("serial 10"));

  auto open = server.Client(TlsClient(certs, "old_ca"), std::chrono::seconds(10));
  ASSERT_EQ(Reach(open).error_code(), grpc::StatusCode::NOT_FOUND);
  auto new_only =
      server.Client(TlsClient(certs, "new_ca"), std::chrono::seconds(10), FreshChannel());
  ASSERT_EQ(Reach(new_only).error_code(), grpc::StatusCode::UNAVAILABLE);

  // The key first: a watcher read between the two renames sees a mismatched pair for one tick.
  certs.Replace(certs.Key("new"), certs.Path("served.key"));
  certs.Replace(certs.Crt("new"), certs.Path("served.crt"));
  const auto rotated = Clock::now();
  grpc::StatusCode code = grpc::StatusCode::UNAVAILABLE;
  while (code != grpc::StatusCode::NOT_FOUND &&
         Clock::now() - rotated < std::chrono::seconds(static_cast<int>(10 * kTimingScale))) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    auto fresh = server.Client(TlsClient(certs, "new_ca"), std::chrono::seconds(5), FreshChannel());
    code = Reach(fresh).error_code();
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - rotated).count();
  EXPECT_EQ(code, grpc::StatusCode::NOT_FOUND)
      << "the new certificate was not served after " << seconds << " s";
  EXPECT_LT(seconds, 3.0 * kTimingScale) << "the watcher re-reads every second";

  // The connection opened before the rotation keeps working, and the SIGHUP check sees the pair.
  EXPECT_EQ(Reach(open).error_code(), grpc::StatusCode::NOT_FOUND);
  auto old_only =
      server.Client(TlsClient(certs, "old_ca"), std::chrono::seconds(10), FreshChannel());
  EXPECT_EQ(Reach(old_only).error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_THAT(server.server().CheckTlsFilesNow().back(), HasSubstr("serial 11"));
}

TEST(TlsTest, StartUpRefusesUnusableFilesWithAMessage) {
  SKIP_WITHOUT_OPENSSL();
  Certificates certs;
  certs.MakeCa("ca");
  certs.Issue("server", "ca", 1, true);
  certs.Issue("other", "ca", 2, true);
  std::ofstream(certs.Path("junk.pem")) << "not a certificate\n";
  auto error = [&](const std::string& cert, const std::string& key,
                   const std::string& client_ca = "") {
    server::TlsFiles files;
    files.cert = cert;
    files.key = key;
    files.client_ca = client_ca;
    const absl::Status status = server::ValidateTlsFiles(files);
    EXPECT_FALSE(status.ok());
    return std::string(status.message());
  };
  EXPECT_THAT(error("", certs.Key("server")), HasSubstr("without --tls-cert"));
  EXPECT_THAT(error(certs.Crt("server"), ""), HasSubstr("without --tls-key"));
  EXPECT_THAT(error(certs.Path("missing.crt"), certs.Key("server")),
              HasSubstr("missing.crt: no such file"));
  EXPECT_THAT(error(certs.Path("junk.pem"), certs.Key("server")),
              HasSubstr("not a PEM certificate"));
  EXPECT_THAT(error(certs.Crt("server"), certs.Path("junk.pem")),
              HasSubstr("not an unencrypted PEM private key"));
  EXPECT_THAT(error(certs.Crt("server"), certs.Key("other")),
              HasSubstr("does not belong to the certificate"));
  EXPECT_THAT(error(certs.Crt("server"), certs.Key("server"), certs.Path("junk.pem")),
              HasSubstr("--tls-client-ca"));

  // The server itself refuses to start, and the flags read the environment.
  server::ServerConfig bad = TlsConfig(certs, "server");
  bad.tls.key = certs.Key("other");
  TestServer mismatched(bad);
  EXPECT_FALSE(mismatched.start_status().ok());
  setenv("TRYON_TLS_CERT", certs.Path("missing.crt").c_str(), 1);
  setenv("TRYON_TLS_KEY", certs.Key("server").c_str(), 1);
  char program[] = "tryon-server";
  char* argv[] = {program};
  auto parsed = server::ParseServerFlags(1, argv);
  unsetenv("TRYON_TLS_CERT");
  unsetenv("TRYON_TLS_KEY");
  ASSERT_FALSE(parsed.ok());
  EXPECT_THAT(std::string(parsed.status().message()), HasSubstr("--tls-cert"));
}

TEST(TlsTest, PlaintextOnANonLoopbackAddressIsWarnedAbout) {
  EXPECT_TRUE(server::IsLoopbackListenAddress("127.0.0.1:50051"));
  EXPECT_TRUE(server::IsLoopbackListenAddress("localhost:0"));
  EXPECT_TRUE(server::IsLoopbackListenAddress("[::1]:50051"));
  EXPECT_FALSE(server::IsLoopbackListenAddress("0.0.0.0:50051"));
  EXPECT_FALSE(server::IsLoopbackListenAddress("[::]:50051"));
  EXPECT_FALSE(server::IsLoopbackListenAddress("10.1.2.3:50051"));
  server::ServerConfig config = TestConfig();
  config.listen = "0.0.0.0:50051";
  server::TryonServer not_started(config);  // TransportLog reads the configuration only
  const std::vector<std::string> lines = not_started.TransportLog();
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_THAT(lines[0], HasSubstr("WARNING"));
  EXPECT_THAT(lines[0], HasSubstr("--tls-cert"));
}

}  // namespace
}  // namespace tryon::testing
