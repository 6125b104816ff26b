// `sonomap write-bag`: a dataset (7-Scenes, TUM RGB-D, a bag, synthetic:office) as a ROS 1 bag of
// depth, color, camera_info and /tf, the input `sonomap map` and ROS tools (rosbag play, rviz)
// read.

#include <cstdio>
#include <filesystem>

#include "command.hpp"
#include "progress.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/io/rosbag.hpp"

namespace sonomap::app {
namespace {

struct WriteBagArgs {
  std::string dataset;
  std::string bag;
  std::string frames = ":";
  std::string compression = "none";
  std::string depth_encoding = "32FC1";
  io::BagOptions topics;
};

void runWriteBag(WriteBagArgs args) {
  orFail(checkOutputsSpareInputs({{"<dataset>", args.dataset}}, {{"<bag>", args.bag}}));
  const FrameRange range = orFail(parseFrameRange(args.frames));
  auto source = orFail(io::openDataset(args.dataset));
  io::BagWriteOptions options;
  options.topics = args.topics;
  options.compression = args.compression == "bz2"   ? io::BagCompression::kBz2
                        : args.compression == "lz4" ? io::BagCompression::kLz4
                                                    : io::BagCompression::kNone;
  options.depth_encoding =
      args.depth_encoding == "16UC1" ? io::BagDepthEncoding::k16UC1 : io::BagDepthEncoding::k32FC1;
  options.first = range.first;
  options.last = range.last;
  std::fprintf(stderr, "sonomap write-bag: %s\n", source->description().c_str());
  Progress progress("writing");
  options.progress = [&](std::size_t done, std::size_t total) { progress.update(done, total); };
  orFail(io::writeBag(*source, args.bag, options));
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(args.bag, ec);
  std::printf("wrote %s (%.1f MB)\n", args.bag.c_str(),
              ec ? 0.0 : static_cast<double>(bytes) / 1e6);
}

}  // namespace

void registerBagCommand(CLI::App& app) {
  auto args = std::make_shared<WriteBagArgs>();
  CLI::App* cmd = app.add_subcommand(
      "write-bag",
      "Write a dataset as a ROS 1 bag (depth, color, camera_info, /tf world -> sensor), readable "
      "by `sonomap map` and by rosbag");
  cmd->add_option("dataset", args->dataset, "Dataset folder, ROS bag or synthetic:office[:N]")
      ->required();
  cmd->add_option("bag", args->bag, "The bag to write")->required();
  cmd->add_option("--frames", args->frames, "Frames A:B (A inclusive, B exclusive)")
      ->capture_default_str();
  cmd->add_option("--compression", args->compression, "Chunk compression")
      ->check(CLI::IsMember({"none", "bz2", "lz4"}))
      ->capture_default_str();
  cmd->add_option("--depth-encoding", args->depth_encoding,
                  "32FC1: metres, exact, NaN invalid; 16UC1: millimetres, rounded")
      ->check(CLI::IsMember({"32FC1", "16UC1"}))
      ->capture_default_str();
  cmd->add_option("--depth-topic", args->topics.depth_topic)->capture_default_str();
  cmd->add_option("--color-topic", args->topics.color_topic)->capture_default_str();
  cmd->add_option("--camera-info-topic", args->topics.camera_info_topic)->capture_default_str();
  args->topics.world_frame = "world";
  args->topics.sensor_frame = "camera";
  cmd->add_option("--world-frame", args->topics.world_frame, "TF parent frame of the poses")
      ->capture_default_str();
  cmd->add_option("--sensor-frame", args->topics.sensor_frame,
                  "TF frame of the images (their header.frame_id)")
      ->capture_default_str();
  cmd->callback([args] { runWriteBag(*args); });
}

}  // namespace sonomap::app
