// What a model was trained on and under which licence, wherever the server lists it: Models.List
// and Get, the Stream, StreamGroup and Generate headers, and motionctl's output. The shipped model
// is CMU data, fit for commercial use; a model trained on Bandai-Namco's (CC BY-NC 4.0) says it
// is non-commercial everywhere; an unknown release is a named error. A client built before these
// fields reads every message as it did.
#include <gtest/gtest.h>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/timestamp.pb.h>
#include <google/protobuf/util/message_differencer.h>

#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "tests/run_tool.h"
#include "tests/server/test_server.h"

namespace fs = std::filesystem;

namespace motion::test {
namespace {

const std::string kCmuLicence = "CMU-mocap (free for research and commercial use)";
const std::string kCmuAttribution =
    "The data used in this project was obtained from mocap.cs.cmu.edu. The database was created "
    "with funding from NSF EIA-0196217.";
const std::string kBandaiAttribution = "Bandai-Namco-Research-Motiondataset, Bandai Namco Research Inc.";

// A version in `root` that is the shipped network with its manifest edited by `edit`.
void copy_model(const fs::path& root, const std::string& version,
                const std::function<void(nlohmann::json&)>& edit) {
  const fs::path dir = root / version;
  fs::create_directory(dir);
  // A model without a projector (filters.projection 0) has no projection.native.
  for (const char* file : {"weights.native", "projection.native"})
    if (fs::exists(default_model_dir() + "/" + file)) fs::copy_file(default_model_dir() + "/" + file, dir / file);
  std::ifstream in(default_model_dir() + "/manifest.json");
  nlohmann::json m = nlohmann::json::parse(in);
  edit(m);
  std::ofstream(dir / "manifest.json") << m.dump(1) << "\n";
}

// The manifest of a model trained on Bandai-Namco's locomotion set.
void as_bandai(nlohmann::json& m) {
  m["config"]["data"]["release"] = "bandai";
  m["data_sources"] = {{{"release", "bandai"},
                        {"dataset", "Bandai-Namco Research Motion Dataset"},
                        {"licence", "CC-BY-NC-4.0"},
                        {"commercial_use", false},
                        {"attribution", kBandaiAttribution}}};
  m["commercial_use"] = false;
}

// `m` (a ModelSummary, ModelDetail, SessionHeader or GenerateHeader) names one source.
template <class Message>
void expect_source(const Message& m, const std::string& release, const std::string& licence,
                   bool commercial, const std::string& attribution) {
  ASSERT_EQ(m.data_sources_size(), 1);
  EXPECT_EQ(m.data_sources(0).release(), release);
  EXPECT_EQ(m.data_sources(0).licence(), licence);
  EXPECT_EQ(m.data_sources(0).commercial_use(), commercial);
  EXPECT_EQ(m.data_sources(0).attribution(), attribution);
  EXPECT_FALSE(m.data_sources(0).dataset().empty());
  EXPECT_EQ(m.commercial_use(), commercial);
}
template <class Message>
void expect_cmu(const Message& m) {
  expect_source(m, "daz", kCmuLicence, true, kCmuAttribution);
}
template <class Message>
void expect_bandai(const Message& m) {
  expect_source(m, "bandai", "CC-BY-NC-4.0", false, kBandaiAttribution);
}

v1::ListModelsResponse list(TestServer& t) {
  auto stub = v1::Models::NewStub(t.channel());
  grpc::ClientContext ctx;
  v1::ListModelsResponse resp;
  EXPECT_TRUE(stub->List(&ctx, {}, &resp).ok());
  return resp;
}

const v1::ModelSummary& summary_of(const v1::ListModelsResponse& r, const std::string& version) {
  for (const auto& m : r.models())
    if (m.version() == version) return m;
  ADD_FAILURE() << version << " not listed";
  return v1::ModelSummary::default_instance();
}

grpc::Status get(TestServer& t, const std::string& version, v1::ModelDetail* out) {
  auto stub = v1::Models::NewStub(t.channel());
  grpc::ClientContext ctx;
  v1::GetModelRequest req;
  req.set_version(version);
  return stub->Get(&ctx, req, out);
}

v1::OpenSession two_frames_of(const std::string& version) {
  v1::OpenSession open;
  open.set_model_version(version);
  open.set_max_frames(2);
  return open;
}

// The header of a one-session StreamGroup call on `version`.
v1::SessionHeader group_header(TestServer& t, const std::string& version) {
  v1::SessionHeader header;
  for (const auto& e : run_group(t.channel(), two_frames_of(version)))
    if (e.has_header()) header = e.header();
  return header;
}

v1::GenerateResponse generate_header(TestServer& t, const std::string& version) {
  auto stub = v1::MotionSynthesis::NewStub(t.channel());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  v1::GenerateRequest req;
  req.set_model_version(version);
  req.set_count(1);
  req.set_frames(2);
  auto reader = stub->Generate(&ctx, req);
  v1::GenerateResponse msg, header;
  while (reader->Read(&msg))
    if (msg.has_header()) header = msg;
  EXPECT_TRUE(reader->Finish().ok());
  return header;
}

// motionctl against `t`: its exit code, stdout and stderr in `out`.
int motionctl(TestServer& t, const std::string& args, std::string& out) {
  return run_tool(MOTION_BINARY_DIR "/client/motionctl --server " + t.address(), args, out);
}

// The line of motionctl's `models list` output that starts with `version`.
std::string listed_line(const std::string& out, const std::string& version) {
  for (size_t at = 0; at < out.size();) {
    const size_t end = std::min(out.find('\n', at), out.size());
    const std::string line = out.substr(at, end - at);
    if (line.rfind(version + " ", 0) == 0) return line;
    at = end + 1;
  }
  return "";
}

TEST(Licence, TheShippedModelIsCmuDataFitForCommercialUseEverywhere) {
  TestServer t;
  const auto listed = list(t);
  ASSERT_TRUE(summary_of(listed, "v1").loaded());
  ASSERT_FALSE(summary_of(listed, "v2").loaded());  // from its manifest alone
  for (const char* version : {"v1", "v2"}) {
    SCOPED_TRACE(version);
    expect_cmu(summary_of(listed, version));
  }
  v1::ModelDetail detail;
  ASSERT_TRUE(get(t, "", &detail).ok());
  expect_cmu(detail);
  expect_cmu(detail.summary());
  const StreamResult stream = run_stream(t.channel(), two_frames_of(""));
  ASSERT_TRUE(stream.status.ok()) << stream.status.error_message();
  expect_cmu(stream.header);
  expect_cmu(group_header(t, ""));
  expect_cmu(generate_header(t, "").header());
  std::string out;
  ASSERT_EQ(motionctl(t, "models list", out), 0) << out;
  EXPECT_NE(listed_line(out, "v1").find(kCmuLicence), std::string::npos) << out;
  EXPECT_EQ(out.find("non-commercial"), std::string::npos) << out;
  ASSERT_EQ(motionctl(t, "stream --frames 2 --format positions", out), 0) << out;
  EXPECT_EQ(out.find("NON-COMMERCIAL"), std::string::npos) << out;
}

TEST(Licence, AModelTrainedOnBandaiIsNonCommercialEverywhere) {
  TestServer t;
  copy_model(t.root(), "bandai", as_bandai);
  expect_bandai(summary_of(list(t), "bandai"));  // before it is loaded
  std::string out;
  ASSERT_EQ(motionctl(t, "models list", out), 0) << out;
  EXPECT_NE(out.find("LICENCE"), std::string::npos) << out;
  EXPECT_NE(listed_line(out, "bandai").find("CC-BY-NC-4.0 (non-commercial)"), std::string::npos) << out;
  EXPECT_EQ(listed_line(out, "v1").find("non-commercial"), std::string::npos) << out;

  v1::ModelDetail detail;
  ASSERT_TRUE(get(t, "bandai", &detail).ok());
  expect_bandai(detail);
  expect_bandai(detail.summary());
  const auto held = t.server().registry().get("bandai");  // listed from the loaded model's info
  const auto loaded = summary_of(list(t), "bandai");
  EXPECT_TRUE(loaded.loaded());
  expect_bandai(loaded);
  const StreamResult stream = run_stream(t.channel(), two_frames_of("bandai"));
  ASSERT_TRUE(stream.status.ok()) << stream.status.error_message();
  expect_bandai(stream.header);
  expect_bandai(group_header(t, "bandai"));
  expect_bandai(generate_header(t, "bandai").header());

  ASSERT_EQ(motionctl(t, "models get bandai", out), 0) << out;
  EXPECT_NE(out.find("commercial use NOT allowed"), std::string::npos) << out;
  EXPECT_NE(out.find("licence: CC-BY-NC-4.0 (non-commercial)"), std::string::npos) << out;
  EXPECT_NE(out.find("attribution: " + kBandaiAttribution), std::string::npos) << out;
  const std::string notice = "model bandai is for NON-COMMERCIAL use only";
  ASSERT_EQ(motionctl(t, "stream --model bandai --frames 2 --format positions", out), 0) << out;
  EXPECT_NE(out.find(notice), std::string::npos) << out;
  EXPECT_NE(out.find(kBandaiAttribution), std::string::npos) << out;
  const fs::path clips = t.root() / ".clips";  // hidden: not a version
  ASSERT_EQ(motionctl(t, "generate --model bandai --count 1 --frames 2 --out-dir " + clips.string(), out), 0)
      << out;
  EXPECT_NE(out.find(notice), std::string::npos) << out;
}

// A manifest whose data release the project knows no licence of (one written before manifests
// recorded their sources, and one that records an unknown source): listed without sources, so
// not as fit for commercial use; loading it is FAILED_PRECONDITION naming the manifest and the
// release; the server goes on serving.
TEST(Licence, AnUnknownReleaseIsANamedErrorNotACrash) {
  TestServer t;
  copy_model(t.root(), "old-kinect", [](nlohmann::json& m) {
    m["config"]["data"]["release"] = "kinect";
    m.erase("data_sources");
    m.erase("commercial_use");
  });
  copy_model(t.root(), "new-kinect", [](nlohmann::json& m) { m["data_sources"][0]["release"] = "kinect"; });
  const auto listed = list(t);
  for (const char* version : {"old-kinect", "new-kinect"}) {
    SCOPED_TRACE(version);
    EXPECT_EQ(summary_of(listed, version).data_sources_size(), 0);
    EXPECT_FALSE(summary_of(listed, version).commercial_use());
    const std::string manifest = (t.root() / version / "manifest.json").string();
    v1::ModelDetail detail;
    grpc::Status status = get(t, version, &detail);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << status.error_message();
    EXPECT_NE(status.error_message().find(manifest), std::string::npos) << status.error_message();
    EXPECT_NE(status.error_message().find("data release 'kinect'"), std::string::npos) << status.error_message();
    status = run_stream(t.channel(), two_frames_of(version)).status;
    EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << status.error_message();
    EXPECT_NE(status.error_message().find(manifest), std::string::npos) << status.error_message();
  }
  std::string out;
  ASSERT_EQ(motionctl(t, "models list", out), 0) << out;
  EXPECT_NE(listed_line(out, "old-kinect").find("unknown"), std::string::npos) << out;
  EXPECT_EQ(motionctl(t, "models get new-kinect", out), 2) << out;
  EXPECT_NE(out.find("kinect"), std::string::npos) << out;
  const StreamResult stream = run_stream(t.channel(), two_frames_of("v1"));
  EXPECT_TRUE(stream.status.ok()) << stream.status.error_message();
  expect_cmu(stream.header);
}

// motion.v1 as a client built before DataSource knows it: today's descriptors without that
// message and the fields that carry it.
class SchemaBeforeDataSources {
 public:
  SchemaBeforeDataSources() {
    namespace pb = google::protobuf;
    pb::FileDescriptorProto timestamp, motion, models;
    pb::Timestamp::descriptor()->file()->CopyTo(&timestamp);
    v1::SessionHeader::descriptor()->file()->CopyTo(&motion);
    v1::ModelSummary::descriptor()->file()->CopyTo(&models);
    const int removed = strip(motion) + strip(models);
    EXPECT_EQ(removed, 1 + 2 * 4);  // DataSource, and data_sources + commercial_use on 4 messages
    for (const auto* file : {&timestamp, &motion, &models}) EXPECT_NE(pool_.BuildFile(*file), nullptr);
  }
  // `message` as such a client reads it (the fields it does not know dropped), read back with
  // today's schema.
  std::unique_ptr<google::protobuf::Message> read(const google::protobuf::Message& message) {
    const auto* type = pool_.FindMessageTypeByName(message.GetDescriptor()->full_name());
    if (!type) {
      ADD_FAILURE() << message.GetDescriptor()->full_name() << " missing";
      return nullptr;
    }
    std::unique_ptr<google::protobuf::Message> old(factory_.GetPrototype(type)->New());
    EXPECT_TRUE(old->ParseFromString(message.SerializeAsString()));
    old->DiscardUnknownFields();
    std::unique_ptr<google::protobuf::Message> back(message.New());
    EXPECT_TRUE(back->ParseFromString(old->SerializeAsString()));
    return back;
  }

 private:
  // Removes DataSource and every data_sources / commercial_use field; returns how many.
  static int strip(google::protobuf::FileDescriptorProto& file) {
    int removed = 0;
    auto* messages = file.mutable_message_type();
    for (int i = messages->size() - 1; i >= 0; --i) {
      if (messages->Get(i).name() != "DataSource") continue;
      messages->DeleteSubrange(i, 1);
      ++removed;
    }
    for (auto& m : *messages) {
      auto* fields = m.mutable_field();
      for (int i = fields->size() - 1; i >= 0; --i) {
        if (fields->Get(i).name() != "data_sources" && fields->Get(i).name() != "commercial_use") continue;
        fields->DeleteSubrange(i, 1);
        ++removed;
      }
    }
    return removed;
  }
  google::protobuf::DescriptorPool pool_;
  google::protobuf::DynamicMessageFactory factory_{&pool_};
};

// Every field such a client knows arrives as before: the message it reads equals the server's
// without the new fields, which the server did send.
void expect_read_as_before(SchemaBeforeDataSources& schema, const google::protobuf::Message& message) {
  SCOPED_TRACE(message.GetDescriptor()->full_name());
  const auto back = schema.read(message);
  ASSERT_NE(back, nullptr);
  EXPECT_LT(back->ByteSizeLong(), message.ByteSizeLong());
  google::protobuf::util::MessageDifferencer same;
  for (const auto* type : {v1::ModelSummary::descriptor(), v1::ModelDetail::descriptor(),
                           v1::SessionHeader::descriptor(), v1::GenerateHeader::descriptor()})
    for (const char* field : {"data_sources", "commercial_use"}) same.IgnoreField(type->FindFieldByName(field));
  std::string differences;
  same.ReportDifferencesToString(&differences);
  EXPECT_TRUE(same.Compare(*back, message)) << differences;
}

TEST(Licence, AClientBuiltBeforeTheseFieldsReadsEveryMessageAsBefore) {
  TestServer t;
  SchemaBeforeDataSources schema;
  expect_read_as_before(schema, list(t));
  v1::ModelDetail detail;
  ASSERT_TRUE(get(t, "", &detail).ok());
  expect_read_as_before(schema, detail);
  v1::StreamResponse stream;
  *stream.mutable_header() = run_stream(t.channel(), two_frames_of("")).header;
  expect_read_as_before(schema, stream);
  v1::GroupResponse group;
  *group.add_events()->mutable_header() = group_header(t, "");
  expect_read_as_before(schema, group);
  expect_read_as_before(schema, generate_header(t, ""));
}

}  // namespace
}  // namespace motion::test
