#include "client/model/episode_video.h"

#include <vector>

#include "core/base/file_util.h"
#include "core/base/status_macros.h"
#include "core/data/dataset.h"

namespace vicx {

absl::StatusOr<EncodedVideo> EncodeEpisode(const Translator& tr, const std::string& dataset,
                                           const std::string& episode) {
  VICX_ASSIGN_OR_RETURN(Episode ep, ReadEpisode(JoinPath(JoinPath(dataset, "episodes"), episode)));
  std::vector<Image> frames;
  for (int i = 0; i < ep.meta.num_frames; ++i) {
    VICX_ASSIGN_OR_RETURN(Image img, ReadModelFrame(ep, i, tr.encoder().reads_mask()));
    frames.push_back(std::move(img));
  }
  return tr.Encode(std::move(frames));
}

}  // namespace vicx
