#include "presenter.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <optional>
#include <vector>

#include <stb/stb_easy_font.h>
#include <vulkan/vulkan_raii.hpp>
// After Vulkan's header, so that GLFW declares its Vulkan functions (glfwCreateWindowSurface).
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "vulkan/context.hpp"
#include "vulkan/errors.hpp"

namespace vkvol::preview {

namespace {

// The swapchain formats the presenter writes bytes into: 8 bits a channel, in either order.
struct ByteOrder {
  vk::Format format;
  int red, green, blue;  // byte offsets within a pixel
};

constexpr ByteOrder kOrders[] = {
    {vk::Format::eB8G8R8A8Srgb, 2, 1, 0},
    {vk::Format::eR8G8B8A8Srgb, 0, 1, 2},
    {vk::Format::eB8G8R8A8Unorm, 2, 1, 0},
    {vk::Format::eR8G8B8A8Unorm, 0, 1, 2},
};

// The message as stb_easy_font can draw it: its table covers the printable ASCII characters
// (32 to 126) only, so a tab becomes a space, another byte outside them (a UTF-8 byte, a
// carriage return) a '?', and trailing line breaks go.
std::string drawable(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto code = static_cast<unsigned char>(c);
    if (c == '\n' || (code >= 32 && code <= 126)) {
      out.push_back(c);
    } else {
      out.push_back(c == '\t' ? ' ' : '?');
    }
  }
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

// Splits `text` into lines no wider than `width` font units (stb_easy_font's), at spaces where it
// can and anywhere in a word longer than a line; the text's own line breaks are kept.
std::vector<std::string> wrap(const std::string& text, int width) {
  const auto measure = [](std::string line) { return stb_easy_font_width(line.data()); };
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    std::string rest = text.substr(start, end - start);
    while (measure(rest) > width) {
      std::size_t fits = 1;
      while (fits < rest.size() && measure(rest.substr(0, fits + 1)) <= width) ++fits;
      const std::size_t space = rest.rfind(' ', fits);
      const std::size_t cut = space != std::string::npos && space > 0 ? space : fits;
      lines.push_back(rest.substr(0, cut));
      rest = rest.substr(cut + (cut == space ? 1 : 0));
    }
    lines.push_back(rest);
    start = end + 1;
  }
  return lines;
}

// Writes `message` over the top of a frame of w x h pixels in `order`: light red text
// (stb_easy_font's quads, each scaled to whole pixels) on the frame darkened to a quarter, as many
// lines as fit, the last ending in "..." when more were cut. The scale grows with the width so
// the text stays readable on a large window, and shrinks to fit a short one.
void draw_message(std::uint8_t* pixels, std::uint32_t w, std::uint32_t h, const ByteOrder& order,
                  const std::string& message) {
  constexpr int kLine = 12;  // stb_easy_font's line advance, in its units
  constexpr int kMargin = 4;
  const int scale = std::max(1, std::min({int(w) / 640 + 1, 3, int(h) / (kLine + 2 * kMargin)}));
  const int usable = int(w) / scale - 2 * kMargin;  // in font units, a margin each side
  if (usable <= 0 || int(h) < (kLine + 2 * kMargin) * scale) return;
  std::vector<std::string> lines = wrap(drawable(message), usable);
  const std::size_t fit = std::size_t((int(h) / scale - 2 * kMargin) / kLine);
  if (lines.size() > fit) {
    lines.resize(fit);
    std::string& last = lines.back();
    while (!last.empty() && stb_easy_font_width((last + "...").data()) > usable) last.pop_back();
    last += "...";
  }
  const std::uint32_t box =
      std::min<std::uint32_t>(h, std::uint32_t((int(lines.size()) * kLine + 2 * kMargin) * scale));
  for (std::size_t i = 0; i < std::size_t(w) * box * 4; i += 4) {
    for (int c : {order.red, order.green, order.blue}) pixels[i + c] /= 4;
  }
  std::vector<char> quads;
  for (std::size_t n = 0; n < lines.size(); ++n) {
    std::string line = lines[n];
    // Quads of 64 bytes (four vertices of 16), at most 11 a character (stb_easy_font's
    // densest glyph); 16 leaves room.
    quads.resize(std::max<std::size_t>(1, line.size()) * 16 * 64);
    const int count = stb_easy_font_print(float(kMargin), float(kMargin + int(n) * kLine),
                                          line.data(), nullptr, quads.data(), int(quads.size()));
    for (int q = 0; q < count; ++q) {
      // Four vertices of x, y, z (floats) and an RGBA colour (4 bytes): 16 bytes each.
      float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
      for (int v = 0; v < 4; ++v) {
        float xy[2];
        std::memcpy(xy, quads.data() + (q * 4 + v) * 16, sizeof xy);
        x0 = std::min(x0, xy[0]);
        x1 = std::max(x1, xy[0]);
        y0 = std::min(y0, xy[1]);
        y1 = std::max(y1, xy[1]);
      }
      const auto px = [&](float u, std::uint32_t limit) {
        return std::min<std::uint32_t>(
            limit, std::uint32_t(std::lround(std::max(0.0f, u) * float(scale))));
      };
      for (std::uint32_t y = px(y0, box); y < px(y1, box); ++y) {
        for (std::uint32_t x = px(x0, w); x < px(x1, w); ++x) {
          std::uint8_t* out = pixels + (std::size_t(y) * w + x) * 4;
          out[order.red] = 255;
          out[order.green] = 110;
          out[order.blue] = 110;
        }
      }
    }
  }
}

class VulkanPresenter final : public Presenter {
 public:
  VulkanPresenter(GLFWwindow* window, bool validation) : window_(window) {
    std::uint32_t count = 0;
    const char** required = glfwGetRequiredInstanceExtensions(&count);
    std::vector<const char*> extensions(required, required + count);
    std::vector<const char*> layers;
    if (validation) {
      layers.push_back(vulkan::kValidationLayer);
      extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    }
    vk::ApplicationInfo app("vkvol-preview", 1, "vkvol", 1, VK_API_VERSION_1_2);
    instance_ = vk::raii::Instance(loader_, vk::InstanceCreateInfo({}, &app, layers, extensions));
    if (validation) messenger_.emplace(instance_, vulkan::messenger_info(&messages_));
    VkSurfaceKHR surface = VK_NULL_HANDLE;
    const VkResult made = glfwCreateWindowSurface(*instance_, window, nullptr, &surface);
    if (made != VK_SUCCESS) {
      throw std::runtime_error("cannot create a Vulkan surface for the window (" +
                               vk::to_string(vk::Result(made)) + ")");
    }
    surface_ = vk::raii::SurfaceKHR(instance_, surface);
  }

  // Picks the device and makes everything but the swapchain.
  Status choose_device(const std::string& wanted) {
    vk::raii::PhysicalDevices devices(instance_);
    std::optional<std::size_t> chosen;
    for (std::size_t i = 0; i < devices.size(); ++i) {
      const auto family = present_family(devices[i]);
      if (!family) continue;
      const std::string name = devices[i].getProperties().deviceName.data();
      if (!chosen || name == wanted) {
        chosen = i;
        family_ = *family;
        device_name_ = name;
      }
      if (name == wanted) break;
    }
    if (!chosen) {
      return vulkan_error(
          "no Vulkan device can present to this window (none has a queue with "
          "graphics, transfer and presentation to the surface)");
    }
    physical_ = std::move(devices[*chosen]);
    float priority = 1.0f;
    vk::DeviceQueueCreateInfo queue_info({}, family_, 1, &priority);
    const char* swapchain_extension = VK_KHR_SWAPCHAIN_EXTENSION_NAME;
    device_ =
        vk::raii::Device(physical_, vk::DeviceCreateInfo({}, queue_info, {}, swapchain_extension));
    queue_ = vk::raii::Queue(device_, family_, 0);
    pool_ = vk::raii::CommandPool(
        device_,
        vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer, family_));
    commands_ = std::move(vk::raii::CommandBuffers(
        device_, vk::CommandBufferAllocateInfo(*pool_, vk::CommandBufferLevel::ePrimary, 1))[0]);
    acquired_ = vk::raii::Semaphore(device_, vk::SemaphoreCreateInfo());
    done_ = vk::raii::Fence(device_, vk::FenceCreateInfo(vk::FenceCreateFlagBits::eSignaled));
    return ok_status();
  }

  Result<bool> present(const ImageRGBA& image, const std::string& overlay) override {
    return vulkan::catch_vulkan_errors("cannot show the frame", [&]() -> Result<bool> {
      // A window resized since the swapchain was made gets a new one.
      int fb_width = 0;
      int fb_height = 0;
      glfwGetFramebufferSize(window_, &fb_width, &fb_height);
      if (fb_width != made_for_[0] || fb_height != made_for_[1]) stale_ = true;
      for (int attempt = 0; attempt < 3; ++attempt) {
        if (stale_ || !swapchain_) {
          if (!make_swapchain()) return false;
        }
        if (show(image, overlay)) return true;
        stale_ = true;  // out of date: made again and tried once more
      }
      return false;
    });
  }

  Status release() override {
    return vulkan::catch_vulkan_errors("cannot let the swapchain go", [&]() -> Status {
      if (!swapchain_) return ok_status();
      device_.waitIdle();
      presented_.clear();
      images_.clear();
      swapchain_.reset();
      made_for_ = {};
      return ok_status();
    });
  }

  std::uint32_t swapchains() const override { return swapchains_; }
  std::uint32_t width() const override { return extent_.width; }
  std::uint32_t height() const override { return extent_.height; }
  std::uint32_t validation_messages() const override { return messages_.load(); }
  const std::string& device_name() const override { return device_name_; }

  ~VulkanPresenter() override {
    if (*device_) device_.waitIdle();
  }

 private:
  std::optional<std::uint32_t> present_family(const vk::raii::PhysicalDevice& physical) const {
    const auto families = physical.getQueueFamilyProperties();
    for (std::uint32_t i = 0; i < families.size(); ++i) {
      const bool graphics =
          static_cast<bool>(families[i].queueFlags & vk::QueueFlagBits::eGraphics);
      if (graphics && physical.getSurfaceSupportKHR(i, *surface_)) return i;
    }
    return std::nullopt;
  }

  // Makes the swapchain for the window's current size; false while it has no area.
  bool make_swapchain() {
    int fb_width = 0;
    int fb_height = 0;
    glfwGetFramebufferSize(window_, &fb_width, &fb_height);
    if (fb_width <= 0 || fb_height <= 0) return false;
    const auto caps = physical_.getSurfaceCapabilitiesKHR(*surface_);
    if (caps.maxImageExtent.width == 0 || caps.maxImageExtent.height == 0) return false;
    vk::Extent2D extent = caps.currentExtent;
    if (extent.width == 0xFFFFFFFFu) {
      extent.width = std::clamp(static_cast<std::uint32_t>(fb_width), caps.minImageExtent.width,
                                caps.maxImageExtent.width);
      extent.height = std::clamp(static_cast<std::uint32_t>(fb_height), caps.minImageExtent.height,
                                 caps.maxImageExtent.height);
    }
    if (!(caps.supportedUsageFlags & vk::ImageUsageFlagBits::eTransferDst)) {
      throw std::runtime_error("the surface's images cannot be written by a copy");
    }
    const auto formats = physical_.getSurfaceFormatsKHR(*surface_);
    const ByteOrder* order = nullptr;
    vk::ColorSpaceKHR space{};
    for (const ByteOrder& candidate : kOrders) {
      for (const auto& format : formats) {
        if (!order && format.format == candidate.format) {
          order = &candidate;
          space = format.colorSpace;
        }
      }
    }
    if (order == nullptr) throw std::runtime_error("the surface has no 8-bit RGBA or BGRA format");
    order_ = *order;
    std::uint32_t images = caps.minImageCount + 1;
    if (caps.maxImageCount > 0) images = std::min(images, caps.maxImageCount);

    device_.waitIdle();
    vk::SwapchainCreateInfoKHR info(
        {}, *surface_, images, order_.format, space, extent, 1,
        vk::ImageUsageFlagBits::eTransferDst, vk::SharingMode::eExclusive, {},
        caps.currentTransform, vk::CompositeAlphaFlagBitsKHR::eOpaque, vk::PresentModeKHR::eFifo,
        VK_TRUE, swapchain_ ? **swapchain_ : vk::SwapchainKHR());
    vk::raii::SwapchainKHR made(device_, info);
    swapchain_.reset();
    swapchain_.emplace(std::move(made));
    images_ = swapchain_->getImages();
    presented_.clear();
    for (std::size_t i = 0; i < images_.size(); ++i) {
      presented_.emplace_back(device_, vk::SemaphoreCreateInfo());
    }
    extent_ = extent;
    made_for_ = {fb_width, fb_height};
    const vk::DeviceSize bytes = vk::DeviceSize(extent.width) * extent.height * 4;
    if (!staging_ || staging_bytes_ < bytes) make_staging(bytes);
    stale_ = false;
    ++swapchains_;
    return true;
  }

  void make_staging(vk::DeviceSize bytes) {
    mapped_ = nullptr;
    memory_.reset();
    staging_.reset();
    staging_.emplace(device_,
                     vk::BufferCreateInfo({}, bytes, vk::BufferUsageFlagBits::eTransferSrc));
    const auto needs = staging_->getMemoryRequirements();
    const auto memory = physical_.getMemoryProperties();
    const auto wanted =
        vk::MemoryPropertyFlagBits::eHostVisible | vk::MemoryPropertyFlagBits::eHostCoherent;
    std::optional<std::uint32_t> type;
    for (std::uint32_t i = 0; i < memory.memoryTypeCount && !type; ++i) {
      if ((needs.memoryTypeBits & (1u << i)) &&
          (memory.memoryTypes[i].propertyFlags & wanted) == wanted) {
        type = i;
      }
    }
    if (!type) throw std::runtime_error("no host-visible coherent memory for the frame's copy");
    memory_.emplace(device_, vk::MemoryAllocateInfo(needs.size, *type));
    staging_->bindMemory(**memory_, 0);
    mapped_ = static_cast<std::uint8_t*>(memory_->mapMemory(0, bytes));
    staging_bytes_ = bytes;
  }

  // The image scaled to fit the extent with its aspect kept (nearest pixel), over black.
  void fill(const ImageRGBA& image) {
    const std::uint32_t w = extent_.width;
    const std::uint32_t h = extent_.height;
    std::memset(mapped_, 0, std::size_t(w) * h * 4);
    for (std::size_t i = 3; i < std::size_t(w) * h * 4; i += 4) mapped_[i] = 255;
    if (image.width == 0 || image.height == 0) return;
    const double scale = std::min(double(w) / image.width, double(h) / image.height);
    const auto shown_w = std::max<std::uint32_t>(1, std::uint32_t(image.width * scale));
    const auto shown_h = std::max<std::uint32_t>(1, std::uint32_t(image.height * scale));
    const std::uint32_t x0 = (w - std::min(w, shown_w)) / 2;
    const std::uint32_t y0 = (h - std::min(h, shown_h)) / 2;
    for (std::uint32_t y = 0; y < std::min(h, shown_h); ++y) {
      const std::uint32_t sy = std::min(image.height - 1, std::uint32_t(y / scale));
      std::uint8_t* row = mapped_ + (std::size_t(y0 + y) * w + x0) * 4;
      for (std::uint32_t x = 0; x < std::min(w, shown_w); ++x) {
        const std::uint32_t sx = std::min(image.width - 1, std::uint32_t(x / scale));
        const float* rgba = &image.pixels[(std::size_t(sy) * image.width + sx) * 4];
        std::uint8_t* out = row + std::size_t(x) * 4;
        out[order_.red] = srgb_byte(rgba[0]);
        out[order_.green] = srgb_byte(rgba[1]);
        out[order_.blue] = srgb_byte(rgba[2]);
      }
    }
  }

  // One acquire, copy and present; false when the swapchain is out of date.
  bool show(const ImageRGBA& image, const std::string& overlay) {
    constexpr std::uint64_t kSecond = 1'000'000'000ull;
    if (device_.waitForFences(*done_, VK_TRUE, 10 * kSecond) != vk::Result::eSuccess) {
      throw std::runtime_error("the previous frame's copy did not finish within 10 s");
    }
    std::uint32_t index = 0;
    try {
      auto [result, acquired] = swapchain_->acquireNextImage(10 * kSecond, *acquired_);
      if (result == vk::Result::eTimeout || result == vk::Result::eNotReady) {
        throw std::runtime_error("no swapchain image became free within 10 s");
      }
      if (result == vk::Result::eSuboptimalKHR) stale_ = true;
      index = acquired;
    } catch (const vk::OutOfDateKHRError&) {
      return false;
    }
    device_.resetFences(*done_);
    fill(image);
    if (!overlay.empty()) {
      draw_message(mapped_, extent_.width, extent_.height, order_, overlay);
    }
    const vk::Image target = images_[index];
    commands_.reset();
    commands_.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
    const vk::ImageSubresourceRange colour(vk::ImageAspectFlagBits::eColor, 0, 1, 0, 1);
    commands_.pipelineBarrier(
        vk::PipelineStageFlagBits::eTransfer, vk::PipelineStageFlagBits::eTransfer, {}, {}, {},
        vk::ImageMemoryBarrier({}, vk::AccessFlagBits::eTransferWrite, vk::ImageLayout::eUndefined,
                               vk::ImageLayout::eTransferDstOptimal, VK_QUEUE_FAMILY_IGNORED,
                               VK_QUEUE_FAMILY_IGNORED, target, colour));
    commands_.copyBufferToImage(
        **staging_, target, vk::ImageLayout::eTransferDstOptimal,
        vk::BufferImageCopy(0, 0, 0,
                            vk::ImageSubresourceLayers(vk::ImageAspectFlagBits::eColor, 0, 0, 1),
                            {0, 0, 0}, {extent_.width, extent_.height, 1}));
    commands_.pipelineBarrier(
        vk::PipelineStageFlagBits::eTransfer, vk::PipelineStageFlagBits::eBottomOfPipe, {}, {}, {},
        vk::ImageMemoryBarrier(vk::AccessFlagBits::eTransferWrite, {},
                               vk::ImageLayout::eTransferDstOptimal,
                               vk::ImageLayout::ePresentSrcKHR, VK_QUEUE_FAMILY_IGNORED,
                               VK_QUEUE_FAMILY_IGNORED, target, colour));
    commands_.end();
    const vk::PipelineStageFlags wait_stage = vk::PipelineStageFlagBits::eTransfer;
    const vk::Semaphore presented = *presented_[index];
    queue_.submit(vk::SubmitInfo(*acquired_, wait_stage, *commands_, presented), *done_);
    try {
      const vk::SwapchainKHR chain = **swapchain_;
      const vk::Result result = queue_.presentKHR(vk::PresentInfoKHR(presented, chain, index));
      if (result == vk::Result::eSuboptimalKHR) stale_ = true;
    } catch (const vk::OutOfDateKHRError&) {
      stale_ = true;  // this frame was copied; the next one goes to a new swapchain
    }
    return true;
  }

  GLFWwindow* window_;
  std::atomic<std::uint32_t> messages_{0};
  vk::raii::Context loader_;
  vk::raii::Instance instance_{nullptr};
  std::optional<vk::raii::DebugUtilsMessengerEXT> messenger_;
  vk::raii::SurfaceKHR surface_{nullptr};
  vk::raii::PhysicalDevice physical_{nullptr};
  std::string device_name_;
  std::uint32_t family_ = 0;
  vk::raii::Device device_{nullptr};
  vk::raii::Queue queue_{nullptr};
  vk::raii::CommandPool pool_{nullptr};
  vk::raii::CommandBuffer commands_{nullptr};
  vk::raii::Semaphore acquired_{nullptr};
  vk::raii::Fence done_{nullptr};
  std::optional<vk::raii::SwapchainKHR> swapchain_;
  std::vector<vk::Image> images_;
  std::vector<vk::raii::Semaphore> presented_;  // one per swapchain image
  vk::Extent2D extent_{};
  std::array<int, 2> made_for_{};  // the framebuffer size the swapchain was made for
  ByteOrder order_{};
  std::optional<vk::raii::Buffer> staging_;
  std::optional<vk::raii::DeviceMemory> memory_;
  std::uint8_t* mapped_ = nullptr;
  vk::DeviceSize staging_bytes_ = 0;
  std::uint32_t swapchains_ = 0;
  bool stale_ = false;
};

}  // namespace

Result<std::unique_ptr<Presenter>> create_presenter(GLFWwindow* window, bool validation,
                                                    const std::string& device_name) {
  return vulkan::catch_vulkan_errors(
      "cannot present to the window", [&]() -> Result<std::unique_ptr<Presenter>> {
        if (validation) {
          vk::raii::Context loader;
          if (Status ok = vulkan::check_validation_layer(loader); !ok) return ok.error();
        }
        auto presenter = std::make_unique<VulkanPresenter>(window, validation);
        if (Status ok = presenter->choose_device(device_name); !ok) return ok.error();
        return std::unique_ptr<Presenter>(std::move(presenter));
      });
}

}  // namespace vkvol::preview
