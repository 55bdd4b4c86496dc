#include "client/rpc/http_wire.h"

#include <stdlib.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/base/file_util.h"
#include "core/base/status_macros.h"
#include "core/image/video.h"

namespace vicx {
namespace {

using nlohmann::json;

constexpr size_t kMaxPlanFrames = 512;

absl::StatusOr<std::string> Dechunk(absl::string_view body) {
  std::string out;
  while (true) {
    const size_t eol = body.find("\r\n");
    if (eol == absl::string_view::npos) return absl::DataLossError("chunked body: truncated");
    std::string size_text(absl::StripAsciiWhitespace(body.substr(0, eol)));
    size_text = size_text.substr(0, size_text.find(';'));
    uint64_t n = 0;
    if (!absl::SimpleHexAtoi(size_text, &n)) return absl::DataLossError("chunked body: bad size");
    body.remove_prefix(eol + 2);
    if (n == 0) return out;
    // Compared without adding to n: a size near 2^64 must not wrap around.
    if (body.size() < 2 || n > body.size() - 2) {
      return absl::DataLossError("chunked body: truncated");
    }
    out.append(body.data(), n);
    body.remove_prefix(n + 2);
  }
}

absl::StatusOr<Image> DecodeB64Png(const json& j, const std::string& field) {
  if (!j.is_object() || !j.contains("png_base64") || !j["png_base64"].is_string()) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": {\"png_base64\": ...} expected"));
  }
  std::string png;
  if (!absl::Base64Unescape(j["png_base64"].get<std::string>(), &png)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".png_base64: not base64"));
  }
  auto img = DecodePng(png);
  if (!img.ok())
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", img.status().message()));
  if (img->channels != 3) return absl::InvalidArgumentError(absl::StrCat(field, ": RGB expected"));
  return img;
}

// OpenCV reads videos from files only.
absl::StatusOr<std::vector<Image>> DecodeMp4(absl::string_view mp4) {
  char tmpl[] = "/tmp/vicx-plan-XXXXXX.mp4";
  const int fd = ::mkstemps(tmpl, 4);
  if (fd < 0) return absl::UnavailableError("cannot create a temporary file for the plan video");
  absl::Status w = WriteAll(fd, mp4, tmpl);
  ::close(fd);
  auto frames =
      w.ok() ? ReadVideoFrames(tmpl, int(kMaxPlanFrames)) : absl::StatusOr<std::vector<Image>>(w);
  ::unlink(tmpl);
  return frames;
}

}  // namespace

absl::StatusOr<HttpResponse> ParseHttpResponse(absl::string_view raw) {
  const size_t head_end = raw.find("\r\n\r\n");
  if (head_end == absl::string_view::npos)
    return absl::DataLossError("HTTP response: no header end");
  std::vector<std::string> lines = absl::StrSplit(raw.substr(0, head_end), "\r\n");
  std::vector<std::string> status_line = absl::StrSplit(lines[0], absl::MaxSplits(' ', 2));
  HttpResponse out;
  if (status_line.size() < 2 || status_line[0].rfind("HTTP/1.", 0) != 0 ||
      !absl::SimpleAtoi(status_line[1], &out.status) || out.status < 100 || out.status > 999) {
    return absl::DataLossError(absl::StrCat("HTTP response: bad status line '",
                                            absl::CHexEscape(lines[0].substr(0, 80)), "'"));
  }
  int64_t content_length = -1;
  bool chunked = false;
  for (size_t i = 1; i < lines.size(); ++i) {
    const size_t colon = lines[i].find(':');
    if (colon == std::string::npos) continue;
    const std::string name = absl::AsciiStrToLower(lines[i].substr(0, colon));
    const std::string value(absl::StripAsciiWhitespace(lines[i].substr(colon + 1)));
    if (name == "content-length" &&
        (!absl::SimpleAtoi(value, &content_length) || content_length < 0)) {
      return absl::DataLossError("HTTP response: bad Content-Length");
    }
    if (name == "transfer-encoding" &&
        absl::AsciiStrToLower(value).find("chunked") != std::string::npos) {
      chunked = true;
    }
  }
  const absl::string_view body = raw.substr(head_end + 4);
  if (chunked) {
    VICX_ASSIGN_OR_RETURN(out.body, Dechunk(body));
  } else if (content_length >= 0) {
    if (body.size() < uint64_t(content_length)) {
      return absl::DataLossError(absl::StrCat("HTTP response: body cut short (", body.size(),
                                              " of ", content_length, " bytes)"));
    }
    out.body = std::string(body.substr(0, size_t(content_length)));
  } else {
    out.body = std::string(body);
  }
  return out;
}

absl::StatusOr<HttpPlan> ParsePlanResponse(const HttpResponse& resp, absl::string_view where) {
  const json j = json::parse(resp.body, nullptr, false);
  if (resp.status != 200) {
    const std::string why =
        (!j.is_discarded() && j.is_object() && j.contains("error") && j["error"].is_string())
            ? j["error"].get<std::string>()
            : resp.body.substr(0, 200);
    return absl::UnavailableError(
        absl::StrCat(where, ": HTTP ", resp.status, ": ", absl::CHexEscape(why)));
  }
  auto bad = [&](absl::string_view why) {
    return absl::DataLossError(absl::StrCat(where, " sent a bad response: ", why));
  };
  if (j.is_discarded() || !j.is_object()) return bad("not a JSON object");
  HttpPlan plan;
  std::string kind = "full_scene";
  if (j.contains("kind")) {
    if (!j["kind"].is_string()) return bad("kind: not a string");
    kind = j["kind"].get<std::string>();
  }
  if (kind != "full_scene" && kind != "arm_only") return bad("kind: not full_scene or arm_only");
  plan.arm_only = kind == "arm_only";
  if (j.contains("frames")) {
    const json& frames = j["frames"];
    if (!frames.is_array()) return bad("frames: not an array");
    if (frames.size() > kMaxPlanFrames) return bad("frames: more than 512");
    for (size_t i = 0; i < frames.size(); ++i) {
      auto img = DecodeB64Png(frames[i], absl::StrCat("frames[", i, "]"));
      if (!img.ok()) return bad(img.status().message());
      if (!plan.frames.empty() &&
          (img->width != plan.frames[0].width || img->height != plan.frames[0].height)) {
        return bad(absl::StrCat("frames[", i, "]: size differs from frames[0]"));
      }
      plan.frames.push_back(std::move(*img));
    }
  } else if (j.contains("mp4_base64") && j["mp4_base64"].is_string()) {
    std::string mp4;
    if (!absl::Base64Unescape(j["mp4_base64"].get<std::string>(), &mp4))
      return bad("mp4_base64: not base64");
    auto frames = DecodeMp4(mp4);
    if (!frames.ok()) return bad(absl::StrCat("mp4_base64: ", frames.status().message()));
    plan.frames = std::move(*frames);
  } else {
    return bad("neither frames nor mp4_base64");
  }
  if (plan.frames.empty()) return bad("no frames");
  return plan;
}

}  // namespace vicx
