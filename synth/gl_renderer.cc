#include "synth/gl_renderer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/glext.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>

namespace mvg::synth {
namespace {

// Both shaders are compiled twice, after "#define LIGHTING 0" (unlit, the
// default: no camera-frame position to interpolate) and "... 1" (headlight).
constexpr const char* kVertexShader = R"(
layout(location = 0) in vec3 a_position_in_world;
layout(location = 1) in vec2 a_uv;
layout(location = 2) in vec4 a_color;
uniform mat4 u_cam_from_world;
uniform mat4 u_clip_from_cam;
out vec2 v_uv;
out vec4 v_color;
#if LIGHTING
out vec3 v_position_in_cam;
#endif
void main() {
  vec4 position_in_cam = u_cam_from_world * vec4(a_position_in_world, 1.0);
#if LIGHTING
  v_position_in_cam = position_in_cam.xyz;
#endif
  v_uv = a_uv;
  v_color = a_color;
  gl_Position = u_clip_from_cam * position_in_cam;
}
)";

// Attachment 0: colour; attachment 1: 1 + the index of the triangle drawn
// (0 = none), from which depth is computed exactly on the CPU.
constexpr const char* kFragmentShader = R"(
in vec2 v_uv;
in vec4 v_color;
#if LIGHTING
in vec3 v_position_in_cam;
#endif
uniform vec4 u_base_color_factor;
uniform int u_has_texture;
uniform sampler2D u_texture;
uniform uint u_triangle_base;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_triangle;
void main() {
  vec4 color = u_base_color_factor * v_color;
  if (u_has_texture != 0) color *= texture(u_texture, v_uv);
#if LIGHTING
  vec3 normal = normalize(cross(dFdx(v_position_in_cam), dFdy(v_position_in_cam)));
  float lambert = abs(dot(normal, normalize(v_position_in_cam)));
  color.rgb *= 0.25 + 0.75 * lambert;
#endif
  o_color = vec4(color.rgb, 1.0);
  o_triangle = u_triangle_base + uint(gl_PrimitiveID) + 1u;
}
)";

std::string GlErrorString(GLenum code) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "0x%04x", code);
  return buffer;
}

bool CheckGl(const char* what, std::string* error) {
  const GLenum code = glGetError();
  if (code == GL_NO_ERROR) return true;
  *error = std::string("OpenGL error ") + GlErrorString(code) + " in " + what;
  return false;
}

GLuint CompileShader(GLenum type, const char* source, std::string* error) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    glGetShaderInfoLog(shader, sizeof(log) - 1, nullptr, log);
    *error = std::string("shader compilation failed: ") + log;
    glDeleteShader(shader);
    return 0;
  }
  return shader;
}

// Consecutive triangles of a mesh drawn (or culled) together.
struct Chunk {
  uint32_t first_triangle = 0;  // Within the mesh.
  uint32_t num_triangles = 0;
  Eigen::AlignedBox3d box_in_world;
};

struct GpuMesh {
  GLuint vao = 0, vbo = 0, ebo = 0;
  GLsizei num_indices = 0;
  std::vector<Chunk> chunks;
  uint32_t triangle_base = 0;
  float size = 0;  // Bounding-box diagonal.
  bool has_uvs = false, has_colors = false;
  Eigen::Vector4f base_color_factor = Eigen::Vector4f::Ones();
  int texture = -1;
};

}  // namespace

struct GlRenderer::Impl {
  OSMesaContext context = nullptr;
  // Not every 4.5 entry point is exported by libOSMesa; these come from
  // OSMesaGetProcAddress.
  PFNGLCLIPCONTROLPROC clip_control = nullptr;
  std::vector<uint8_t> dummy_buffer = std::vector<uint8_t>(4 * 4 * 4);
  struct Program {
    GLuint id = 0;
    GLint loc_cam_from_world = -1, loc_clip_from_cam = -1, loc_factor = -1, loc_has_texture = -1,
          loc_texture = -1, loc_triangle_base = -1;
  };
  Program programs[2];  // Unlit, lit.
  GLuint fbo = 0, color_rb = 0, triangle_rb = 0, depth_rb = 0;
  std::vector<WorldTriangle> triangles;
  std::vector<uint8_t> rgba;  // Readback buffer.
  int fbo_width = 0, fbo_height = 0;
  std::vector<GpuMesh> meshes;
  std::vector<GLuint> textures;
  Eigen::Vector3f background = Eigen::Vector3f::Zero();

  void ReleaseScene() {
    for (GpuMesh& mesh : meshes) {
      glDeleteVertexArrays(1, &mesh.vao);
      glDeleteBuffers(1, &mesh.vbo);
      glDeleteBuffers(1, &mesh.ebo);
    }
    meshes.clear();
    if (!textures.empty()) glDeleteTextures(static_cast<GLsizei>(textures.size()), textures.data());
    textures.clear();
  }

  bool EnsureFramebuffer(int width, int height, std::string* error) {
    if (fbo != 0 && width == fbo_width && height == fbo_height) return true;
    if (fbo == 0) {
      glGenFramebuffers(1, &fbo);
      glGenRenderbuffers(1, &color_rb);
      glGenRenderbuffers(1, &triangle_rb);
      glGenRenderbuffers(1, &depth_rb);
    }
    glBindRenderbuffer(GL_RENDERBUFFER, color_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glBindRenderbuffer(GL_RENDERBUFFER, triangle_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_R32UI, width, height);
    glBindRenderbuffer(GL_RENDERBUFFER, depth_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, width, height);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_rb);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_RENDERBUFFER, triangle_rb);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb);
    const GLenum draw_buffers[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    glDrawBuffers(2, draw_buffers);
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
      *error = "framebuffer of " + std::to_string(width) + "x" + std::to_string(height) +
               " is incomplete (status " + GlErrorString(status) + ")";
      return false;
    }
    fbo_width = width;
    fbo_height = height;
    return CheckGl("framebuffer setup", error);
  }
};

void PinholeClipFromCam(const PinholeView& view, double m[16]) {
  // Column-major. clip = M (u, v, w, 1): ndc_x = 2 x / W - 1 and
  // ndc_y = 1 - 2 y / H for the COLMAP pixel (x, y) of (u, v, w), so that the
  // window position (ndc + 1) / 2 * size equals x and H - y. Depth is
  // reversed (ndc_z = 1 at near, 0 at far, with glClipControl's [0, 1] range)
  // so that a float depth buffer keeps its precision far away.
  const double W = view.width, H = view.height, n = view.near_z, f = view.far_z;
  std::memset(m, 0, 16 * sizeof(double));
  m[0] = 2 * view.fx / W;         // (0, 0)
  m[8] = 2 * view.cx / W - 1;     // (0, 2)
  m[5] = -2 * view.fy / H;        // (1, 1)
  m[9] = 1 - 2 * view.cy / H;     // (1, 2)
  m[10] = -n / (f - n);           // (2, 2)
  m[14] = f * n / (f - n);        // (2, 3)
  m[11] = 1;                      // (3, 2): clip_w = w.
}

std::unique_ptr<GlRenderer> GlRenderer::Create(int raster_threads, std::string* error) {
  if (raster_threads > 0 && std::getenv("LP_NUM_THREADS") == nullptr) {
    setenv("LP_NUM_THREADS", std::to_string(raster_threads).c_str(), 1);
  }
  std::unique_ptr<GlRenderer> renderer(new GlRenderer());
  renderer->impl_ = std::make_unique<Impl>();
  Impl& impl = *renderer->impl_;
  const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0,
                         OSMESA_STENCIL_BITS, 0, OSMESA_ACCUM_BITS, 0,
                         OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION, 4, OSMESA_CONTEXT_MINOR_VERSION, 5, 0};
  impl.context = OSMesaCreateContextAttribs(attribs, nullptr);
  if (impl.context == nullptr) {
    *error = "OSMesaCreateContextAttribs failed to create an OpenGL 4.5 core context";
    return nullptr;
  }
  if (!OSMesaMakeCurrent(impl.context, impl.dummy_buffer.data(), GL_UNSIGNED_BYTE, 4, 4)) {
    *error = "OSMesaMakeCurrent failed";
    return nullptr;
  }
  impl.clip_control = reinterpret_cast<PFNGLCLIPCONTROLPROC>(OSMesaGetProcAddress("glClipControl"));
  if (impl.clip_control == nullptr) {
    *error = "OSMesa has no glClipControl (OpenGL 4.5 needed)";
    return nullptr;
  }
  for (int lighting = 0; lighting < 2; ++lighting) {
    const std::string prefix = std::string("#version 450 core\n#define LIGHTING ") + (lighting ? "1" : "0") + "\n";
    const GLuint vs = CompileShader(GL_VERTEX_SHADER, (prefix + kVertexShader).c_str(), error);
    if (vs == 0) return nullptr;
    const GLuint fs = CompileShader(GL_FRAGMENT_SHADER, (prefix + kFragmentShader).c_str(), error);
    if (fs == 0) return nullptr;
    Impl::Program& program = impl.programs[lighting];
    program.id = glCreateProgram();
    glAttachShader(program.id, vs);
    glAttachShader(program.id, fs);
    glLinkProgram(program.id);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = 0;
    glGetProgramiv(program.id, GL_LINK_STATUS, &ok);
    if (!ok) {
      char log[2048] = {0};
      glGetProgramInfoLog(program.id, sizeof(log) - 1, nullptr, log);
      *error = std::string("shader link failed: ") + log;
      return nullptr;
    }
    program.loc_cam_from_world = glGetUniformLocation(program.id, "u_cam_from_world");
    program.loc_clip_from_cam = glGetUniformLocation(program.id, "u_clip_from_cam");
    program.loc_factor = glGetUniformLocation(program.id, "u_base_color_factor");
    program.loc_has_texture = glGetUniformLocation(program.id, "u_has_texture");
    program.loc_texture = glGetUniformLocation(program.id, "u_texture");
    program.loc_triangle_base = glGetUniformLocation(program.id, "u_triangle_base");
  }
  GLint max_rb = 0, max_viewport[2] = {0, 0};
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_rb);
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_viewport);
  renderer->max_size_ = std::min<int>(max_rb, std::min(max_viewport[0], max_viewport[1]));
  if (!CheckGl("context setup", error)) return nullptr;
  return renderer;
}

GlRenderer::~GlRenderer() {
  if (impl_ && impl_->context) {
    impl_->ReleaseScene();
    OSMesaDestroyContext(impl_->context);
  }
}

Eigen::Vector3f GlRenderer::Background() const { return impl_->background; }

const std::vector<WorldTriangle>& GlRenderer::Triangles() const { return impl_->triangles; }

std::string GlRenderer::RendererName() const {
  const GLubyte* name = glGetString(GL_RENDERER);
  const GLubyte* version = glGetString(GL_VERSION);
  return std::string(name ? reinterpret_cast<const char*>(name) : "?") + ", OpenGL " +
         (version ? reinterpret_cast<const char*>(version) : "?");
}

bool GlRenderer::Upload(const Scene& scene, std::string* error) {
  Impl& impl = *impl_;
  // Another context may have been made current since (one per renderer).
  if (!OSMesaMakeCurrent(impl.context, impl.dummy_buffer.data(), GL_UNSIGNED_BYTE, 4, 4)) {
    *error = "OSMesaMakeCurrent failed";
    return false;
  }
  impl.ReleaseScene();
  impl.triangles.clear();
  impl.background = scene.background;
  for (const Texture& texture : scene.textures) {
    GLuint id = 0;
    glGenTextures(1, &id);
    glBindTexture(GL_TEXTURE_2D, id);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, texture.width, texture.height, 0, GL_RGBA,
                 GL_UNSIGNED_BYTE, texture.rgba.data());
    const Sampler& s = texture.sampler;
    const bool mipmaps = s.min_filter >= 0x2700 && s.min_filter <= 0x2703;  // *_MIPMAP_*
    if (mipmaps) glGenerateMipmap(GL_TEXTURE_2D);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, s.min_filter);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, s.mag_filter);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, s.wrap_s);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, s.wrap_t);
    impl.textures.push_back(id);
    if (!CheckGl(("texture upload of '" + texture.name + "'").c_str(), error)) return false;
  }
  for (const Mesh& mesh : scene.meshes) {
    if (mesh.indices.empty()) continue;
    GpuMesh gpu;
    Eigen::AlignedBox3f box;
    for (const Eigen::Vector3f& p : mesh.positions_in_world) box.extend(p);
    gpu.size = box.diagonal().norm();
    gpu.triangle_base = static_cast<uint32_t>(impl.triangles.size());
    // Chunks of kChunkTriangles consecutive triangles (the builtin meshes
    // list them row by row, so a chunk is compact) for frustum culling.
    constexpr uint32_t kChunkTriangles = 1024;
    const uint32_t num_triangles = static_cast<uint32_t>(mesh.indices.size() / 3);
    for (uint32_t first = 0; first < num_triangles; first += kChunkTriangles) {
      Chunk chunk;
      chunk.first_triangle = first;
      chunk.num_triangles = std::min(kChunkTriangles, num_triangles - first);
      for (uint32_t k = 3 * first; k < 3 * (first + chunk.num_triangles); ++k) {
        chunk.box_in_world.extend(mesh.positions_in_world[mesh.indices[k]].cast<double>());
      }
      gpu.chunks.push_back(chunk);
    }
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      WorldTriangle triangle;
      triangle.a = mesh.positions_in_world[mesh.indices[t]].cast<double>();
      triangle.b = mesh.positions_in_world[mesh.indices[t + 1]].cast<double>();
      triangle.c = mesh.positions_in_world[mesh.indices[t + 2]].cast<double>();
      triangle.normal = (triangle.b - triangle.a).cross(triangle.c - triangle.a);
      triangle.d = triangle.normal.dot(triangle.a);
      impl.triangles.push_back(triangle);
    }
    gpu.has_uvs = !mesh.uvs.empty();
    gpu.has_colors = !mesh.colors.empty();
    if (mesh.material >= 0) {
      gpu.base_color_factor = scene.materials[mesh.material].base_color_factor;
      gpu.texture = scene.materials[mesh.material].texture;
    }
    // Interleaved position (3), uv (2), colour (4) floats.
    const size_t n = mesh.positions_in_world.size();
    std::vector<float> vertices(n * 9);
    for (size_t i = 0; i < n; ++i) {
      float* v = &vertices[i * 9];
      for (int k = 0; k < 3; ++k) v[k] = mesh.positions_in_world[i][k];
      v[3] = gpu.has_uvs ? mesh.uvs[i].x() : 0.f;
      v[4] = gpu.has_uvs ? mesh.uvs[i].y() : 0.f;
      for (int k = 0; k < 4; ++k) v[5 + k] = gpu.has_colors ? mesh.colors[i][k] : 1.f;
    }
    glGenVertexArrays(1, &gpu.vao);
    glBindVertexArray(gpu.vao);
    glGenBuffers(1, &gpu.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, gpu.vbo);
    glBufferData(GL_ARRAY_BUFFER, vertices.size() * sizeof(float), vertices.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &gpu.ebo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, gpu.ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, mesh.indices.size() * sizeof(uint32_t),
                 mesh.indices.data(), GL_STATIC_DRAW);
    const GLsizei stride = 9 * sizeof(float);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(0));
    glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(3 * sizeof(float)));
    glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(5 * sizeof(float)));
    for (GLuint a = 0; a < 3; ++a) glEnableVertexAttribArray(a);
    glBindVertexArray(0);
    gpu.num_indices = static_cast<GLsizei>(mesh.indices.size());
    impl.meshes.push_back(gpu);
    if (!CheckGl("mesh upload", error)) return false;
  }
  // Small meshes first: objects usually stand in front of the big ground and
  // walls, so the depth test then rejects most of those hidden fragments
  // before shading (less overdraw on llvmpipe). Triangle ids do not depend on
  // the order, and the order is fixed, so images stay deterministic.
  std::stable_sort(impl.meshes.begin(), impl.meshes.end(),
                   [](const GpuMesh& a, const GpuMesh& b) { return a.size < b.size; });
  return true;
}

bool GlRenderer::Render(const PinholeView& view, const RenderSettings& settings,
                        RenderBuffers* out, std::string* error) {
  Impl& impl = *impl_;
  if (view.width <= 0 || view.height <= 0 || view.width > max_size_ || view.height > max_size_) {
    *error = "render size " + std::to_string(view.width) + "x" + std::to_string(view.height) +
             " is outside 1.." + std::to_string(max_size_);
    return false;
  }
  if (!OSMesaMakeCurrent(impl.context, impl.dummy_buffer.data(), GL_UNSIGNED_BYTE, 4, 4)) {
    *error = "OSMesaMakeCurrent failed";
    return false;
  }
  if (!impl.EnsureFramebuffer(view.width, view.height, error)) return false;
  glBindFramebuffer(GL_FRAMEBUFFER, impl.fbo);
  glViewport(0, 0, view.width, view.height);
  glEnable(GL_DEPTH_TEST);
  impl.clip_control(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
  glDepthFunc(GL_GREATER);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  const float background[4] = {impl.background.x(), impl.background.y(), impl.background.z(), 1.f};
  glClearBufferfv(GL_COLOR, 0, background);
  // Without triangle ids only the colour is drawn (fragment outputs to
  // buffers that are not drawn are discarded).
  const GLenum draw_buffers[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glDrawBuffers(settings.triangle_ids ? 2 : 1, draw_buffers);
  if (settings.triangle_ids) {
    const GLuint no_triangle[4] = {0, 0, 0, 0};
    glClearBufferuiv(GL_COLOR, 1, no_triangle);
  }
  const float far_depth = 0.f;  // Reversed depth.
  glClearBufferfv(GL_DEPTH, 0, &far_depth);

  const Impl::Program& program = impl.programs[settings.lighting ? 1 : 0];
  glUseProgram(program.id);
  double clip_from_cam[16];
  PinholeClipFromCam(view, clip_from_cam);
  const Eigen::Matrix4d cam_from_world_4 = [&] {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topRows<3>() = view.cam_from_world.ToMatrix();
    return m;
  }();
  float clip_f[16], cam_f[16];
  for (int i = 0; i < 16; ++i) {
    clip_f[i] = static_cast<float>(clip_from_cam[i]);
    cam_f[i] = static_cast<float>(cam_from_world_4.data()[i]);  // Eigen is column-major.
  }
  glUniformMatrix4fv(program.loc_clip_from_cam, 1, GL_FALSE, clip_f);
  glUniformMatrix4fv(program.loc_cam_from_world, 1, GL_FALSE, cam_f);
  glUniform1i(program.loc_texture, 0);
  glActiveTexture(GL_TEXTURE0);
  // Conservative frustum culling of chunks: a chunk is skipped only when all
  // eight corners of its box are outside one clip plane, so nothing that
  // could reach a pixel is skipped and the image is the same as without.
  const Eigen::Matrix4d clip_from_world = Eigen::Map<const Eigen::Matrix4d>(clip_from_cam) * cam_from_world_4;
  const auto outside = [&](const Eigen::AlignedBox3d& box) {
    int out_mask_all = 0x3f;  // Bits: x < -w, x > w, y < -w, y > w, z < 0, z > w.
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector4d c = clip_from_world * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k)).homogeneous();
      int mask = 0;
      if (c.x() < -c.w()) mask |= 1;
      if (c.x() > c.w()) mask |= 2;
      if (c.y() < -c.w()) mask |= 4;
      if (c.y() > c.w()) mask |= 8;
      if (c.z() < 0) mask |= 16;
      if (c.z() > c.w()) mask |= 32;
      out_mask_all &= mask;
      if (out_mask_all == 0) return false;
    }
    return true;
  };
  for (const GpuMesh& mesh : impl.meshes) {
    glUniform4fv(program.loc_factor, 1, mesh.base_color_factor.data());
    glUniform1i(program.loc_has_texture, mesh.texture >= 0 ? 1 : 0);
    if (mesh.texture >= 0) glBindTexture(GL_TEXTURE_2D, impl.textures[mesh.texture]);
    glBindVertexArray(mesh.vao);
    for (const Chunk& chunk : mesh.chunks) {
      if (outside(chunk.box_in_world)) continue;
      // gl_PrimitiveID restarts at 0 in every draw call.
      glUniform1ui(program.loc_triangle_base, mesh.triangle_base + chunk.first_triangle);
      glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(3 * chunk.num_triangles), GL_UNSIGNED_INT,
                     reinterpret_cast<void*>(static_cast<uintptr_t>(3 * chunk.first_triangle) * sizeof(uint32_t)));
    }
  }
  glBindVertexArray(0);

  out->width = view.width;
  out->height = view.height;
  const size_t num_pixels = static_cast<size_t>(view.width) * view.height;
  out->rgb.resize(num_pixels * 3);
  out->triangle.resize(settings.triangle_ids ? num_pixels : 0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  // RGBA is the attachment's own layout (a straight copy in Mesa; GL_RGB
  // takes a per-pixel conversion path); drop alpha here.
  impl.rgba.resize(num_pixels * 4);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, view.width, view.height, GL_RGBA, GL_UNSIGNED_BYTE, impl.rgba.data());
  // GL rows are bottom-up, ours top-down: flip while dropping alpha.
  for (int r = 0; r < view.height; ++r) {
    const uint8_t* src = &impl.rgba[static_cast<size_t>(view.height - 1 - r) * view.width * 4];
    uint8_t* dst = &out->rgb[static_cast<size_t>(r) * view.width * 3];
    for (int c = 0; c < view.width; ++c) {
      dst[3 * c] = src[4 * c];
      dst[3 * c + 1] = src[4 * c + 1];
      dst[3 * c + 2] = src[4 * c + 2];
    }
  }
  if (settings.triangle_ids) {
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    glReadPixels(0, 0, view.width, view.height, GL_RED_INTEGER, GL_UNSIGNED_INT, out->triangle.data());
  }
  if (!CheckGl("render", error)) return false;
  if (settings.triangle_ids) {
    const size_t id_row = view.width;
    for (int r = 0; r < view.height / 2; ++r) {
      const int s = view.height - 1 - r;
      std::swap_ranges(&out->triangle[r * id_row], &out->triangle[r * id_row] + id_row, &out->triangle[s * id_row]);
    }
  }
  return true;
}

}  // namespace mvg::synth
