#include "client/eval/run_video.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace vicx {
namespace {

constexpr int kScale = 2;        // panels are enlarged so that paths and text stay legible
constexpr int kHeaderRows = 24;  // a text line above the panels
// In the frames' RGB order; magenta and green are colours neither scene uses.
const cv::Scalar kPlanned(235, 40, 235), kExecuted(40, 220, 60), kText(235, 235, 235);

cv::Mat Wrap(Image& im) { return cv::Mat(im.height, im.width, CV_8UC3, im.pixels.data()); }

// Draws `px` (unscaled pixel coordinates) as a polyline into the panel whose left edge is `x0`.
void DrawPath(cv::Mat& canvas, const std::vector<std::array<double, 2>>& px, int x0,
              const cv::Scalar& color) {
  std::vector<cv::Point> pts;
  for (const auto& [c, r] : px) {
    if (std::isfinite(c) && std::isfinite(r)) {
      pts.emplace_back(x0 + int(std::lround(c * kScale)),
                       kHeaderRows + int(std::lround(r * kScale)));
    }
  }
  if (pts.size() >= 2) cv::polylines(canvas, pts, false, color, 2, cv::LINE_AA);
}

}  // namespace

absl::StatusOr<std::unique_ptr<RunVideo>> RunVideo::Open(const std::string& path, sim::Env& env,
                                                         sim::Renderer& renderer, std::string title,
                                                         double fps) {
  std::unique_ptr<RunVideo> v(new RunVideo(env, renderer));
  const int w = renderer.options().width * kScale, h = renderer.options().height * kScale;
  VICX_ASSIGN_OR_RETURN(v->writer_, Mp4Writer::Open(path, 2 * w, h + kHeaderRows, fps));
  v->title_ = std::move(title);
  return v;
}

void RunVideo::OnPlan(int cycle, const PlanVideo& plan, const std::vector<RobotState>& states) {
  cycle_ = cycle;
  plan_frames_ = plan.frames;
  planned_px_.clear();
  for (const RobotState& s : states) {
    planned_px_.push_back(renderer_.Project(env_.model(), env_.data(), {s[0], s[1], s[2]}));
  }
  if (executed_px_.empty()) {
    executed_px_.push_back(renderer_.Project(env_.model(), env_.data(), env_.Hand()));
  }
}

void RunVideo::OnStep(size_t waypoint) {
  if (!status_.ok()) return;
  try {
    status_ = WriteFrame(waypoint);
  } catch (const cv::Exception& e) {  // e.g. a plan frame OpenCV cannot scale
    status_ = absl::InternalError(absl::StrCat("run video: ", e.what()));
  }
}

absl::Status RunVideo::WriteFrame(size_t waypoint) {
  const int pw = renderer_.options().width, ph = renderer_.options().height;
  executed_px_.push_back(renderer_.Project(env_.model(), env_.data(), env_.Hand()));
  VICX_RETURN_IF_ERROR(renderer_.RenderRgb(env_.model(), env_.data(), &rgb_));
  Image frame(2 * pw * kScale, ph * kScale + kHeaderRows, 3);
  cv::Mat canvas = Wrap(frame);
  const cv::Size panel(pw * kScale, ph * kScale);
  if (!plan_frames_.empty()) {
    const Image& plan = plan_frames_[std::min(waypoint, plan_frames_.size() - 1)];
    const cv::Mat src(plan.height, plan.width, plan.channels == 1 ? CV_8UC1 : CV_8UC3,
                      const_cast<uint8_t*>(plan.pixels.data()));  // only read
    cv::Mat rgb;
    if (plan.channels == 1) {
      cv::cvtColor(src, rgb, cv::COLOR_GRAY2RGB);
    } else {
      rgb = src;
    }
    cv::Mat left = canvas(cv::Rect(0, kHeaderRows, panel.width, panel.height));
    cv::resize(rgb, left, panel, 0, 0, cv::INTER_NEAREST);
  }
  cv::Mat right = canvas(cv::Rect(panel.width, kHeaderRows, panel.width, panel.height));
  cv::resize(Wrap(rgb_), right, panel, 0, 0, cv::INTER_NEAREST);
  for (int x0 : {0, panel.width}) DrawPath(canvas, planned_px_, x0, kPlanned);
  DrawPath(canvas, executed_px_, panel.width, kExecuted);
  if (waypoint < planned_px_.size()) {
    const auto [c, r] = planned_px_[waypoint];
    if (std::isfinite(c) && std::isfinite(r)) {
      for (int x0 : {0, panel.width}) {
        cv::circle(canvas,
                   {x0 + int(std::lround(c * kScale)), kHeaderRows + int(std::lround(r * kScale))},
                   4, kPlanned, cv::FILLED, cv::LINE_AA);
      }
    }
  }
  const std::string text = absl::StrCat(
      title_, "   cycle ", cycle_, "   step ", env_.step(), "   waypoint ", waypoint, "/",
      planned_px_.empty() ? 0 : planned_px_.size() - 1, env_.succeeded() ? "   SUCCESS" : "");
  cv::putText(canvas, text, {6, kHeaderRows - 7}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kText, 1,
              cv::LINE_AA);
  cv::putText(canvas, "plan (magenta: translated path)", {6, kHeaderRows + 16},
              cv::FONT_HERSHEY_SIMPLEX, 0.4, kText, 1, cv::LINE_AA);
  cv::putText(canvas, "executed (green: hand path)", {panel.width + 6, kHeaderRows + 16},
              cv::FONT_HERSHEY_SIMPLEX, 0.4, kText, 1, cv::LINE_AA);
  VICX_RETURN_IF_ERROR(writer_->Write(frame));
  ++frames_;
  return absl::OkStatus();
}

absl::Status RunVideo::Finish() {
  VICX_RETURN_IF_ERROR(status_);
  return writer_->Close();
}

}  // namespace vicx
