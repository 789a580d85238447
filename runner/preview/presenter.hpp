// The preview's window output: a Vulkan surface and swapchain for a GLFW window, on an instance
// and device of its own. The engine renders headless exactly as vkvol-runner does; its image is
// copied into the swapchain image (scaled to fit, sRGB-encoded over black). The swapchain is made
// again when the window's size changes or the surface says it is out of date, and released while
// the window is minimised (made again when it is restored).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "image_io.hpp"
#include "result.hpp"

struct GLFWwindow;

namespace vkvol::preview {

class Presenter {
 public:
  virtual ~Presenter() = default;
  // Shows `image`, with `overlay` (a message, wrapped to the window) over its top when it is not
  // empty; false when the window has no area (minimised) and nothing was shown.
  virtual Result<bool> present(const ImageRGBA& image, const std::string& overlay) = 0;
  // Lets the swapchain go (a minimised window); the next present makes one again.
  virtual Status release() = 0;
  // Swapchains made so far (the first, then one for each resize or out-of-date surface).
  virtual std::uint32_t swapchains() const = 0;
  virtual std::uint32_t width() const = 0;  // the swapchain's extent
  virtual std::uint32_t height() const = 0;
  virtual std::uint32_t validation_messages() const = 0;
  virtual const std::string& device_name() const = 0;
};

// A presenter on the device whose name is `device_name` when it can present to the window, else
// the first that can; `validation` turns on the Khronos layer and counts its messages.
Result<std::unique_ptr<Presenter>> create_presenter(GLFWwindow* window, bool validation,
                                                    const std::string& device_name);

}  // namespace vkvol::preview
