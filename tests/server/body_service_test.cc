// The body RPCs on a real server with the real survey and the MakeHuman template: Predict
// (answered at once) and the adapt_body job (prediction, adaptation, posing).

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/makehuman_template.h"
#include "core/body/measurements.h"
#include "core/body/template_file.h"
#include "core/mesh/gltf_codec.h"
#include "tests/core/body/independent_body_measures.h"
#include "tests/server/test_server.h"
#include "tests/test_data.h"

namespace tryon::testing {
namespace {

using ::testing::HasSubstr;

// One server for the suite: preparing the template's adapter (factorization, bindings) costs
// about a second, and every test after the first reuses it, as a real server would.
class BodyServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!DataExists("makehuman/base.obj") || !DataExists("ansur2/ANSUR_II_FEMALE_train.csv")) {
      return;
    }
    templates_ =
        std::filesystem::temp_directory_path() / ("tryon-templates-" + std::to_string(::getpid()));
    std::filesystem::create_directories(templates_);
    auto body = body::LoadMakeHumanTemplate(DataPath("makehuman"));
    ASSERT_TRUE(body.ok()) << body.status();
    ASSERT_TRUE(body::WriteTemplateFile(*body, (templates_ / "makehuman.drc").string()).ok());
    auto set = body::DefineMeasurements(*body);
    ASSERT_TRUE(set.ok()) << set.status();
    measurements_ = new body::MeasurementSet(*std::move(set));
    server::ServerConfig config = TestConfig();
    config.ansur_dir = DataPath("ansur2");
    config.templates_dir = templates_.string();
    server_ = new TestServer(config);
    ASSERT_TRUE(server_->start_status().ok()) << server_->start_status();
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    delete measurements_;
    measurements_ = nullptr;
    if (!templates_.empty()) std::filesystem::remove_all(templates_);
  }
  void SetUp() override {
    TRYON_REQUIRE_DATA("makehuman/base.obj");
    TRYON_REQUIRE_DATA("ansur2/ANSUR_II_FEMALE_train.csv");
    ASSERT_NE(server_, nullptr);
  }

  grpc::Status Predict(const v1::PredictRequest& request, v1::PredictResponse* response) {
    auto stub = v1::Tryon::NewStub(
        grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials()));
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    return stub->Predict(&context, request, response);
  }

  static v1::JobRequest Adapt(std::map<std::string, double> measurements) {
    v1::JobRequest request;
    request.mutable_adapt_body()->set_gender("female");
    for (const auto& [k, v] : measurements)
      (*request.mutable_adapt_body()->mutable_measurements())[k] = v;
    return request;
  }

  static inline TestServer* server_ = nullptr;
  // The template's measurement places, for the test's own tape on the decoded bodies.
  static inline body::MeasurementSet* measurements_ = nullptr;
  static inline std::filesystem::path templates_;
};

TEST_F(BodyServiceTest, PredictKeepsGivenValuesAndReportsUncertainty) {
  v1::PredictRequest request;
  request.set_gender("female");
  (*request.mutable_measurements())["stature"] = 1650;
  (*request.mutable_measurements())["weightkg"] = 62;
  v1::PredictResponse response;
  ASSERT_TRUE(Predict(request, &response).ok());
  EXPECT_EQ(response.measurements_size(), 93);  // every ANSUR II measurement column
  for (const v1::MeasurementValue& m : response.measurements()) {
    if (m.name() == "stature") {
      EXPECT_EQ(m.value(), 1650);
      EXPECT_EQ(m.source(), "given");
      EXPECT_EQ(m.stddev(), 0);
    }
    if (m.name() == "crotchheight") {
      EXPECT_EQ(m.source(), "predicted");
      // Women of 1650 mm have a crotch height near 0.46 x stature; the survey's conditional SD
      // given stature and weight is about 19 mm (docs/BODY_PREDICTION.md).
      EXPECT_NEAR(m.value(), 760, 40);
      EXPECT_GT(m.stddev(), 10);
      EXPECT_LT(m.stddev(), 30);
    }
  }
}

TEST_F(BodyServiceTest, PredictRejectsUnknownNamesAndAbsurdValues) {
  v1::PredictRequest request;
  request.set_gender("female");
  (*request.mutable_measurements())["statue"] = 1650;
  v1::PredictResponse response;
  grpc::Status status = Predict(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("stature"));  // the close name is suggested
  request.clear_measurements();
  (*request.mutable_measurements())["stature"] = 16500;
  EXPECT_EQ(Predict(request, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  request.set_gender("robot");
  EXPECT_EQ(Predict(request, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(BodyServiceTest, AdaptBodyMeetsTheGivenMeasurementsAndCarriesTheSkeleton) {
  auto client = server_->Client();
  std::vector<v1::JobEvent> events;
  grpc::Status status = client.Run(Adapt({{"stature", 1650}, {"waistcircumference", 780}}),
                                   [&](const v1::JobEvent& e) { events.push_back(e); });
  ASSERT_TRUE(status.ok()) << status.error_message();
  const v1::JobResult& result = events.back().result();
  ASSERT_EQ(result.meshes_size(), 1);
  int given = 0;
  for (const v1::MeasurementValue& m : result.measurements()) {
    if (m.source() != "given") continue;
    ++given;
    ASSERT_TRUE(m.has_measured()) << m.name();
    // The adapter iterates until girths are within 0.5 mm and lengths within 0.3 mm.
    EXPECT_NEAR(m.measured(), m.value(), 1.0) << m.name();
  }
  EXPECT_EQ(given, 2);
  auto body = body::DecodeTemplate(result.meshes(0).draco(), "body");
  ASSERT_TRUE(body.ok()) << body.status();
  EXPECT_EQ(body->mesh.num_vertices(), 13380);
  EXPECT_EQ(body->skeleton.num_bones(), 163);
  const double height =
      body->mesh.positions.col(1).maxCoeff() - body->mesh.positions.col(1).minCoeff();
  EXPECT_NEAR(height, 1650, 5);  // stature is the vertex height of the rest-pose body
  // The decoded body read by the test's own tape at the predicted omphalion height
  // (independent_body_measures.h): the 780 mm asked, to the adapter's 0.5 mm plus float32
  // transport; the template itself reads 785 mm at 1666 mm, so 780 at 1650 is a real change
  // of shape, not a rescale (which would read 778).
  // The waist is taken at the omphalion height the server predicted (its table's value).
  body::MeasurementMap asked;
  for (const v1::MeasurementValue& m : result.measurements()) asked[m.name()] = m.value();
  ASSERT_TRUE(asked.count("waistheightomphalion"));
  // Every measurement the body carries is measured on it; each girth says where it was taken,
  // the waist at the omphalion height asked (here predicted from stature and waist).
  int carried = 0, girths = 0;
  for (const v1::MeasurementValue& m : result.measurements()) {
    carried += m.has_measured();
    girths += m.has_measured_at_height();
    if (m.name() == "waistcircumference") {
      ASSERT_TRUE(m.has_measured_at_height());
      EXPECT_NEAR(m.measured_at_height(), asked.at("waistheightomphalion"), 1e-6);
    }
    // The body's own landmarks are moved to the predicted heights (the 5 mm).
    if (m.name() == "waistheightomphalion" || m.name() == "chestheight" ||
        m.name() == "buttockheight") {
      EXPECT_NEAR(m.measured(), m.value(), 1.0) << m.name();
    }
  }
  EXPECT_EQ(result.warnings_size(), 0);
  EXPECT_EQ(carried, static_cast<int>(measurements_->definitions.size()));
  EXPECT_EQ(girths, 12);  // the underbust too, tryon's own ("measured")
  const double waist = IndependentMeasure(body->mesh.positions, body->mesh.faces, *measurements_,
                                          "waistcircumference", &asked);
  EXPECT_NEAR(waist, 780, 1.0);
  EXPECT_NEAR(IndependentMeasure(body->mesh.positions, body->mesh.faces, *measurements_, "stature"),
              1650, 0.5);
}

// The adapted body as a .glb (the mesh alone: no glTF skin yet): the stature the request asked,
// read from the decoded file in mm, and the measurement table in the file's extras.
TEST_F(BodyServiceTest, AdaptBodyAsGlbCarriesTheMeasurements) {
  auto client = server_->Client();
  v1::JobRequest request = Adapt({{"stature", 1650}, {"waistcircumference", 780}});
  request.mutable_output()->set_format(v1::MESH_FORMAT_GLB);
  std::vector<v1::JobEvent> events;
  grpc::Status status = client.Run(request, [&](const v1::JobEvent& e) { events.push_back(e); });
  ASSERT_TRUE(status.ok()) << status.error_message();
  const v1::JobResult& result = events.back().result();
  ASSERT_EQ(result.meshes_size(), 1);
  EXPECT_TRUE(result.meshes(0).draco().empty());
  auto body = mesh::DecodeGlb(result.meshes(0).glb(), "body");
  ASSERT_TRUE(body.ok()) << body.status();
  const double height = body->positions.col(1).maxCoeff() - body->positions.col(1).minCoeff();
  EXPECT_NEAR(height, 1650, 1.0);  // 14-bit positions over 1.65 m: 0.1 mm steps
  const std::string& glb = result.meshes(0).glb();
  uint32_t json_length = 0;
  std::memcpy(&json_length, glb.data() + 12, 4);
  const std::string json = glb.substr(20, json_length);
  EXPECT_THAT(json, HasSubstr("\"job_type\":\"adapt_body\""));
  EXPECT_THAT(json, HasSubstr("\"waistcircumference\""));
  EXPECT_THAT(json, HasSubstr("measured_at_height"));
}

// A buttock point asked 3 mm above the crotch (ANSUR has such subjects) is out of the body's
// reach: the job still succeeds, meets the hip girth at the asked height, and says so.
TEST_F(BodyServiceTest, AdaptBodyWarnsOfALandmarkHeightOutOfReach) {
  auto client = server_->Client();
  std::vector<v1::JobEvent> events;
  grpc::Status status = client.Run(Adapt({{"stature", 1650},
                                          {"crotchheight", 760},
                                          {"buttockheight", 763},
                                          {"buttockcircumference", 980}}),
                                   [&](const v1::JobEvent& e) { events.push_back(e); });
  ASSERT_TRUE(status.ok()) << status.error_message();
  const v1::JobResult& result = events.back().result();
  ASSERT_EQ(result.warnings_size(), 1);
  EXPECT_THAT(result.warnings(0), ::testing::HasSubstr("buttockheight = 763 mm"));
  EXPECT_THAT(result.warnings(0), ::testing::HasSubstr("out of this body's reach"));
  for (const v1::MeasurementValue& m : result.measurements()) {
    if (m.name() == "buttockheight") {
      EXPECT_GT(m.measured(), 763.0 + 5.0);  // held back
    }
    if (m.name() == "buttockcircumference") {
      EXPECT_NEAR(m.measured(), 980.0, 1.0);
      EXPECT_NEAR(m.measured_at_height(), 763.0, 1e-6);
    }
  }
  // The reported worst miss is the held-back landmark's, not hidden.
  EXPECT_GT(result.quality().at("max_measurement_error_mm"), 5.0);
}

TEST_F(BodyServiceTest, AdaptBodyRejectsBadRequestsClearly) {
  auto client = server_->Client();
  auto run = [&](const v1::JobRequest& request) {
    return client.Run(request, [](const v1::JobEvent&) {});
  };
  grpc::Status status = run(Adapt({{"stature", -3}}));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("stature"));
  v1::JobRequest unknown_template = Adapt({{"stature", 1650}});
  unknown_template.mutable_adapt_body()->set_template_name("nobody");
  status = run(unknown_template);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(status.error_message(), HasSubstr("makehuman"));
  v1::JobRequest bad_pose = Adapt({{"stature", 1650}});
  bad_pose.mutable_adapt_body()->mutable_pose()->mutable_bvh()->set_bvh("HIERARCHY\nROOT\n{");
  status = run(bad_pose);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("line"));
  v1::JobRequest bad_bone = Adapt({{"stature", 1650}});
  (*bad_bone.mutable_adapt_body()
        ->mutable_pose()
        ->mutable_rotations()
        ->mutable_rotations())["tail.L"]
      .set_w(1);
  status = run(bad_bone);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("tail.L"));
}

TEST_F(BodyServiceTest, AdaptBodyRefinesToASilhouette) {
  auto client = server_->Client();
  v1::JobRequest request = Adapt({{"stature", 1650}, {"waistcircumference", 780}});
  auto level = [&](const std::string& name, double height, double front, double side) {
    v1::SilhouetteLevel* l = request.mutable_adapt_body()->add_silhouette();
    l->set_name(name);
    l->set_height_mm(height);
    l->set_front_mm(front);
    l->set_side_mm(side);
  };
  // A waist flatter and wider than the template's sections give, and a level by height.
  level("waist", 0, 300, 180);
  level("", 900, 340, 230);
  std::vector<v1::JobEvent> events;
  grpc::Status status = client.Run(request, [&](const v1::JobEvent& e) { events.push_back(e); });
  ASSERT_TRUE(status.ok()) << status.error_message();
  bool staged = false;
  for (const v1::JobEvent& e : events) {
    if (e.has_stage_finished() && e.stage_finished().name() == "contour_refinement") {
      staged = true;
      EXPECT_GT(e.stage_finished().wall_ms(), 0);
      EXPECT_EQ(e.stage_finished().stats().at("levels"), 2);
    }
  }
  EXPECT_TRUE(staged);
  const v1::JobResult& result = events.back().result();
  ASSERT_EQ(result.silhouette_size(), 2);
  for (const v1::SilhouetteResult& l : result.silhouette()) {
    // The refinement stops once every width is within 0.5 mm.
    EXPECT_NEAR(l.front_measured_mm(), l.front_mm(), 1.0) << l.height_mm();
    EXPECT_NEAR(l.side_measured_mm(), l.side_mm(), 1.0) << l.height_mm();
    EXPECT_FALSE(l.legs());
  }
  EXPECT_GT(result.quality().at("silhouette_max_error_before_mm"), 5.0);
  EXPECT_LE(result.quality().at("silhouette_max_error_mm"), 1.0);
  // The stature is a height: the refinement moves the body across, not up.
  for (const v1::MeasurementValue& m : result.measurements()) {
    if (m.name() == "stature") {
      EXPECT_NEAR(m.measured(), 1650, 1.0);
    }
  }
}

TEST_F(BodyServiceTest, AdaptBodyRejectsBadSilhouettesNamingTheField) {
  auto client = server_->Client();
  auto run = [&](const v1::JobRequest& request) {
    return client.Run(request, [](const v1::JobEvent&) {});
  };
  auto with_level = [&](const std::string& name, double height, double front, double side) {
    v1::JobRequest request = Adapt({{"stature", 1650}});
    v1::SilhouetteLevel* l = request.mutable_adapt_body()->add_silhouette();
    l->set_name(name);
    l->set_height_mm(height);
    l->set_front_mm(front);
    l->set_side_mm(side);
    return request;
  };
  grpc::Status status = run(with_level("waist", 0, 300, 0));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("adapt_body.silhouette[0].side_mm"));
  status = run(with_level("belly", 0, 300, 200));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("adapt_body.silhouette[0].name"));
  v1::JobRequest unsorted = with_level("", 1000, 300, 200);
  *unsorted.mutable_adapt_body()->add_silhouette() = unsorted.adapt_body().silhouette(0);
  status = run(unsorted);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("adapt_body.silhouette[1].height_mm"));
  // Plausible for a person but not on this body: the calves (the core's check, in the job).
  status = run(with_level("", 250, 300, 200));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("outside the refinable range"));
}

TEST_F(BodyServiceTest, AdaptBodyPosesWithABvhFrame) {
  auto client = server_->Client();
  auto bvh = [] {
    std::ifstream in(DataPath("makehuman/poses/walk1.bvh"));
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  v1::JobRequest request = Adapt({{"stature", 1700}});
  request.mutable_adapt_body()->mutable_pose()->mutable_bvh()->set_bvh(bvh);
  request.mutable_adapt_body()->mutable_pose()->mutable_bvh()->set_frame(7);
  std::vector<v1::JobEvent> events;
  grpc::Status status = client.Run(request, [&](const v1::JobEvent& e) { events.push_back(e); });
  ASSERT_TRUE(status.ok()) << status.error_message();
  auto posed = body::DecodeTemplate(events.back().result().meshes(0).draco(), "posed");
  ASSERT_TRUE(posed.ok());
  // Walking moves the arms and legs: the posed body differs from the rest pose by centimetres
  // at the extremities, yet keeps its vertex count and its height within a walking stride's dip.
  v1::JobRequest rest = Adapt({{"stature", 1700}});
  events.clear();
  ASSERT_TRUE(client.Run(rest, [&](const v1::JobEvent& e) { events.push_back(e); }).ok());
  auto rest_body = body::DecodeTemplate(events.back().result().meshes(0).draco(), "rest");
  ASSERT_TRUE(rest_body.ok());
  const double max_motion =
      (posed->mesh.positions - rest_body->mesh.positions).rowwise().norm().maxCoeff();
  EXPECT_GT(max_motion, 50);
  EXPECT_LT(max_motion, 1700);
}

}  // namespace
}  // namespace tryon::testing
