#include "core/video.h"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "absl/strings/str_cat.h"

namespace vicx {

absl::Status WriteMp4Atomic(const std::string& path, const std::vector<Image>& frames, double fps) {
  if (frames.empty()) return absl::InvalidArgumentError("video has no frames");
  const int w = frames[0].width, h = frames[0].height;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].width != w || frames[i].height != h || frames[i].channels != 3) {
      return absl::InvalidArgumentError(absl::StrCat("video frame ", i, " differs in size"));
    }
  }
  if (!(fps > 0 && fps <= 240))
    return absl::InvalidArgumentError("video fps must be within (0, 240]");
  // The container is chosen from the extension, so the temporary name keeps ".mp4".
  const std::string tmp = absl::StrCat(path, ".tmp.", ::getpid(), ".mp4");
  try {
    cv::VideoWriter writer(tmp, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, cv::Size(w, h));
    if (!writer.isOpened())
      return absl::UnavailableError(absl::StrCat("cannot open video writer for '", path, "'"));
    cv::Mat bgr;
    for (const Image& f : frames) {
      cv::Mat rgb(h, w, CV_8UC3, const_cast<uint8_t*>(f.pixels.data()));
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      writer.write(bgr);
    }
    writer.release();
  } catch (const cv::Exception& e) {
    std::remove(tmp.c_str());
    return absl::InternalError(absl::StrCat("video encoding failed: ", e.what()));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return absl::InternalError(absl::StrCat("cannot rename video into '", path, "'"));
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

}  // namespace vicx
