#pragma once
// The session options that mapGeometry's and mapRealtime's option structs share (the two are
// separate types with the same fields), for a run over `range` with `progress`.

#include "sonomap/pipeline/mapping_session.hpp"

namespace sonomap::pipeline {

template <typename RunOptions>
SessionOptions sessionOptionsOf(const RunOptions& options, const FrameRange& range,
                                const ProgressCallback& progress) {
  SessionOptions s;
  s.cloud = options.cloud;
  s.integration = options.integration;
  s.labeler = options.labeler;
  if constexpr (requires { options.staged_labeler; }) s.staged_labeler = options.staged_labeler;
  s.guard = options.guard;
  s.after_frame = options.after_frame;
  s.after_frame_every = options.after_frame_every;
  s.first_position = range.first;
  s.progress = progress;
  s.frames_expected = range.last - range.first;
  return s;
}

}  // namespace sonomap::pipeline
