// Runs two segmentation networks (ONNX, the sonomap input contract: input_nhwc [1,H,W,3] float RGB
// 0..255) with OpenCV DNN on the same images and prints, per image, the fraction of pixels where
// their class maps agree, as one JSON object per line. A network with a score output ([1,C,H,W])
// is reduced to labels by an argmax over C. Used by tests/models (the converter's tests).
//
//   sonomap_onnx_agreement SIZE A.onnx B.onnx IMAGE...
// SIZE is one input form for both networks or FORM_A,FORM_B; a form is S (stretch to S x S),
// HxW (stretch to H x W) or letterbox:S (DeepLab style: long side to S, top-left, pad 127.5;
// only the image part of the class map is compared). A class map smaller than the input is resized
// (nearest) to the input; B's class map is resized (nearest) to A's when they differ. Exit codes: 0
// ok, 1 a file could not be read or a network could not be run, 2 usage.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace {

struct InputForm {
  int height = 0;
  int width = 0;
  bool letterbox = false;
};

bool parsePositive(const std::string& text, int* value) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v <= 0 || v > 8192) return false;
  *value = static_cast<int>(v);
  return true;
}

bool parseForm(std::string text, InputForm* form) {
  const std::string prefix = "letterbox:";
  if (text.rfind(prefix, 0) == 0) {
    form->letterbox = true;
    text = text.substr(prefix.size());
  }
  const auto x = text.find('x');
  if (x == std::string::npos) {
    if (!parsePositive(text, &form->height)) return false;
    form->width = form->height;
    return true;
  }
  return !form->letterbox && parsePositive(text.substr(0, x), &form->height) &&
         parsePositive(text.substr(x + 1), &form->width);
}

/// Class map (CV_32S) of `image` (BGR) through `net`; for a letterbox form only its image part.
cv::Mat labelsOf(cv::dnn::Net& net, const cv::Mat& image, const InputForm& form) {
  cv::Size content(form.width, form.height);
  if (form.letterbox) {
    const double scale = static_cast<double>(form.width) / std::max(image.cols, image.rows);
    content = cv::Size(cvRound(image.cols * scale), cvRound(image.rows * scale));
  }
  cv::Mat resized, rgb;
  cv::resize(image, resized, content, 0, 0, cv::INTER_LINEAR);
  cv::cvtColor(resized, rgb, cv::COLOR_BGR2RGB);
  cv::Mat rgb_f(form.height, form.width, CV_32FC3, cv::Scalar::all(127.5));
  rgb.convertTo(rgb_f(cv::Rect(cv::Point(0, 0), content)), CV_32F);
  const int h = form.height;
  const int w = form.width;
  const int dims[4] = {1, h, w, 3};
  cv::Mat blob(4, dims, CV_32F, rgb_f.data);
  net.setInput(blob.clone(), "input_nhwc");
  cv::Mat out = net.forward();
  // The output may be smaller than the input (scores at the network's stride): labels at its
  // size, then nearest-neighbour to the input size.
  const int oh = out.size[out.dims - 2];
  const int ow = out.size[out.dims - 1];
  cv::Mat labels(oh, ow, CV_32S);
  const std::size_t plane = static_cast<std::size_t>(oh) * static_cast<std::size_t>(ow);
  if (out.dims == 3 || (out.dims == 4 && out.size[1] == 1)) {
    const float* p = out.ptr<float>();
    for (std::size_t i = 0; i < plane; ++i) labels.ptr<int>()[i] = static_cast<int>(p[i]);
  } else if (out.dims == 4) {
    const int c = out.size[1];
    const float* p = out.ptr<float>();
    for (std::size_t i = 0; i < plane; ++i) {
      int best = 0;
      for (int k = 1; k < c; ++k) {
        if (p[static_cast<std::size_t>(k) * plane + i] >
            p[static_cast<std::size_t>(best) * plane + i])
          best = k;
      }
      labels.ptr<int>()[i] = best;
    }
  } else {
    throw std::runtime_error("unexpected output with " + std::to_string(out.dims) + " dims");
  }
  if (oh != h || ow != w) cv::resize(labels, labels, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  return labels(cv::Rect(cv::Point(0, 0), content)).clone();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s SIZE A.onnx B.onnx IMAGE...\n", argv[0]);
    return 2;
  }
  const std::string size = argv[1];
  const auto comma = size.find(',');
  InputForm form_a, form_b;
  if (!parseForm(size.substr(0, comma), &form_a) ||
      !parseForm(comma == std::string::npos ? size : size.substr(comma + 1), &form_b)) {
    std::fprintf(stderr, "%s: SIZE '%s' is not S, HxW or letterbox:S (optionally A,B)\n", argv[0],
                 argv[1]);
    return 2;
  }
  cv::setNumThreads(1);
  try {
    cv::dnn::Net a = cv::dnn::readNetFromONNX(argv[2]);
    cv::dnn::Net b = cv::dnn::readNetFromONNX(argv[3]);
    for (int i = 4; i < argc; ++i) {
      const cv::Mat image = cv::imread(argv[i], cv::IMREAD_COLOR);
      if (image.empty()) {
        std::fprintf(stderr, "%s: cannot read image\n", argv[i]);
        return 1;
      }
      const cv::Mat la = labelsOf(a, image, form_a);
      cv::Mat lb = labelsOf(b, image, form_b);
      if (lb.size() != la.size()) cv::resize(lb, lb, la.size(), 0, 0, cv::INTER_NEAREST);
      const int same = cv::countNonZero(la == lb);
      const int pixels = la.rows * la.cols;
      std::printf("{\"image\": \"%s\", \"pixels\": %d, \"agree\": %d, \"fraction\": %.6f}\n",
                  argv[i], pixels, same, static_cast<double>(same) / pixels);
      std::fflush(stdout);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
