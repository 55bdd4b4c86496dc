#include "core/image/video.h"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <filesystem>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace vicx {

struct Mp4Writer::Impl {
  std::string path, tmp;
  int width = 0, height = 0;
  cv::VideoWriter writer;
  cv::Mat bgr;
  bool closed = false;
};

absl::StatusOr<std::unique_ptr<Mp4Writer>> Mp4Writer::Open(const std::string& path, int width,
                                                           int height, double fps) {
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide) {
    return absl::InvalidArgumentError(
        absl::StrCat("video size ", width, "x", height, " is out of range"));
  }
  if (!(fps > 0 && fps <= 240))
    return absl::InvalidArgumentError("video fps must be within (0, 240]");
  std::unique_ptr<Mp4Writer> w(new Mp4Writer());
  w->impl_ = std::make_unique<Impl>();
  Impl& im = *w->impl_;
  im.path = path;
  // The container is chosen from the extension, so the temporary name keeps ".mp4".
  im.tmp = absl::StrCat(path, ".tmp.", ::getpid(), ".mp4");
  im.width = width;
  im.height = height;
  try {
    // FFmpeg named outright: left to choose, OpenCV tries GStreamer first and logs its failure.
    im.writer.open(im.tmp, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps,
                   cv::Size(width, height));
  } catch (const cv::Exception& e) {
    std::remove(im.tmp.c_str());
    return absl::UnavailableError(
        absl::StrCat("cannot open video writer for '", path, "': ", e.what()));
  }
  if (!im.writer.isOpened()) {
    std::remove(im.tmp.c_str());
    return absl::UnavailableError(absl::StrCat("cannot open video writer for '", path, "'"));
  }
  return w;
}

Mp4Writer::~Mp4Writer() {
  if (impl_ && !impl_->closed) {
    impl_->writer.release();
    std::remove(impl_->tmp.c_str());
  }
}

absl::Status Mp4Writer::Write(const Image& f) {
  Impl& im = *impl_;
  if (im.closed) return absl::FailedPreconditionError("video already closed");
  if (f.width != im.width || f.height != im.height || f.channels != 3 ||
      f.pixels.size() != size_t(f.width) * f.height * 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("video frame is not ", im.width, "x", im.height, " RGB"));
  }
  try {
    cv::Mat rgb(im.height, im.width, CV_8UC3, const_cast<uint8_t*>(f.pixels.data()));
    cv::cvtColor(rgb, im.bgr, cv::COLOR_RGB2BGR);
    im.writer.write(im.bgr);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("video encoding failed: ", e.what()));
  }
  return absl::OkStatus();
}

absl::Status Mp4Writer::Close() {
  Impl& im = *impl_;
  if (im.closed) return absl::OkStatus();
  im.writer.release();
  im.closed = true;
  if (std::rename(im.tmp.c_str(), im.path.c_str()) != 0) {
    std::remove(im.tmp.c_str());
    return absl::InternalError(absl::StrCat("cannot rename video into '", im.path, "'"));
  }
  return absl::OkStatus();
}

Image TileImages(const std::vector<const Image*>& images, int per_row) {
  if (images.empty() || per_row < 1) return Image();
  const int w = images[0]->width, h = images[0]->height;
  const int rows = (int(images.size()) + per_row - 1) / per_row;
  const int cols = std::min<int>(per_row, int(images.size()));
  Image out(w * cols, h * rows, 3);
  for (size_t i = 0; i < images.size(); ++i) {
    const int r = int(i) / per_row, c = int(i) % per_row;
    for (int y = 0; y < h; ++y) {
      std::memcpy(out.row(r * h + y) + size_t(c) * w * 3, images[i]->row(y), size_t(w) * 3);
    }
  }
  return out;
}

namespace {

absl::Status CheckSameSize(const std::vector<Image>& frames, const std::string& where) {
  const Image& f = frames.back();
  if (f.width != frames.front().width || f.height != frames.front().height) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": frame ", frames.size() - 1, " is ", f.width, "x", f.height,
                     ", frame 0 is ", frames.front().width, "x", frames.front().height));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<Image>> ReadFrameDir(const std::string& dir, int max_frames) {
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = absl::AsciiStrToLower(e.path().filename().string());
    if (e.is_regular_file() && (absl::EndsWith(name, ".png") || absl::EndsWith(name, ".jpg") ||
                                absl::EndsWith(name, ".jpeg"))) {
      files.push_back(e.path().string());
    }
  }
  if (ec) return absl::NotFoundError(absl::StrCat(dir, ": ", ec.message()));
  if (files.empty())
    return absl::InvalidArgumentError(absl::StrCat(dir, ": no PNG or JPEG frames"));
  if (int(files.size()) > max_frames) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir, ": ", files.size(), " frames, at most ", max_frames));
  }
  std::sort(files.begin(), files.end());
  std::vector<Image> frames;
  for (const std::string& f : files) {
    auto img = ReadPng(f);  // PNG or JPEG
    if (!img.ok()) return absl::InvalidArgumentError(absl::StrCat(f, ": ", img.status().message()));
    frames.push_back(std::move(*img));
    if (absl::Status st = CheckSameSize(frames, dir); !st.ok()) return st;
  }
  return frames;
}

}  // namespace

absl::StatusOr<std::vector<Image>> ReadVideoFrames(const std::string& path, int max_frames) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    const std::string arm = path + "/arm";
    if (std::filesystem::is_directory(arm, ec)) return ReadFrameDir(arm, max_frames);
    return ReadFrameDir(path, max_frames);
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat(path, ": no such video file or frame directory"));
  }
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  if (!cap.isOpened())
    return absl::InvalidArgumentError(absl::StrCat(path, ": not a readable video"));
  std::vector<Image> frames;
  cv::Mat bgr, rgb;
  while (cap.read(bgr)) {
    if (int(frames.size()) >= max_frames) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": more than ", max_frames, " frames"));
    }
    if (bgr.empty() || bgr.type() != CV_8UC3) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": frame ", frames.size(), " is not 8-bit colour"));
    }
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    Image img(rgb.cols, rgb.rows, 3);
    for (int y = 0; y < rgb.rows; ++y) std::memcpy(img.row(y), rgb.ptr(y), size_t(rgb.cols) * 3);
    frames.push_back(std::move(img));
    if (absl::Status st = CheckSameSize(frames, path); !st.ok()) return st;
  }
  if (frames.empty())
    return absl::InvalidArgumentError(absl::StrCat(path, ": the video has no frames"));
  return frames;
}

}  // namespace vicx
