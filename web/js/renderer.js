// The WebGL2 renderer: the light field's tiles in one texture-array atlas with a page table, and a
// fragment shader per scheme that computes each output pixel exactly as the C++ kernel does
// (render/kernel.h, render/blend.h): the per-frame plan's float operands from kernel.js (row
// bases and column products, so the shader does only the kernel's own additions, division and
// products), the same integer tap rules, and the same exact integer blends (texelFetch and
// integer arithmetic; quadrilinear's 64-bit sums in three 32-bit parts). Remote frames are shown
// by a second program that copies a frame texture to the canvas.
//
// The atlas (TileAtlas) is a TEXTURE_2D_ARRAY of RGB8 layers, each a grid of tile-sized slots;
// the page table is an R32I texture with one texel per (camera, tile), laid out as the cameras'
// tile grids side by side, holding the tile's slot or -1. Local clients fill every slot,
// on-demand clients an LRU subset (tile_cache.js); the shader is the same.

import { bilinear_in_st, bilinear_in_uv, column_forms, row_forms, slab_bounds } from './kernel.js';

const kVertexShader = `#version 300 es
void main() {
  // One triangle covering the viewport.
  vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
  gl_Position = vec4(p, 0.0, 1.0);
}`;

function light_field_shader(scheme) {
  return `#version 300 es
precision highp float;
precision highp int;
precision highp sampler2D;
precision highp isampler2D;
precision highp sampler2DArray;
#define UV_LINEAR ${bilinear_in_uv(scheme) ? 1 : 0}
#define ST_LINEAR ${bilinear_in_st(scheme) ? 1 : 0}

uniform sampler2D u_forms;       // rows 0-1: each raster row's bases; rows 2-3: each column's products
uniform isampler2D u_pages;      // (j tiles_x + tx, k tiles_y + ty) -> slot, or -1
uniform sampler2DArray u_atlas;  // RGB8 slots
uniform int u_height;
uniform vec4 u_min, u_max;       // the widened slab, in coordinate units (u, v, x, y)
uniform ivec4 u_last;            // each axis's last tap value
uniform vec3 u_background;
uniform int u_cameras_u, u_tiles_x, u_tiles_y, u_tile_size, u_slot_columns, u_slots_per_layer;
out vec4 out_color;

bool g_missing = false;

// Raster pixel (x, y) of camera (j, k), from its tile's slot.
uvec3 camera_pixel(int j, int k, int x, int y) {
  int tx = x / u_tile_size, ty = y / u_tile_size;
  int slot = texelFetch(u_pages, ivec2(j * u_tiles_x + tx, k * u_tiles_y + ty), 0).r;
  if (slot < 0) { g_missing = true; return uvec3(0u); }
  int layer = slot / u_slots_per_layer;
  int within = slot - layer * u_slots_per_layer;
  int ox = (within % u_slot_columns) * u_tile_size, oy = (within / u_slot_columns) * u_tile_size;
  vec4 texel = texelFetch(u_atlas, ivec3(ox + x - tx * u_tile_size, oy + y - ty * u_tile_size, layer), 0);
  return uvec3(round(texel.rgb * 255.0));
}

// kernel.h's axis_tap: truncation finds the half unit; linear: first tap, second tap, weight of
// the second in 1/1024 units; nearest: floor(c + 1/2).
ivec3 tap_linear(float c, int last) {
  int r = (int(c) + 1) >> 1;
  int q = min(max(r, 0), last);
  int w = q & 1023;
  return ivec3(q >> 10, (q >> 10) + ((w + 1023) >> 10), w);
}
int tap_nearest(float c, int last) {
  return min(max((int(c) + 1024) >> 11, 0), last);
}

// The four products of two axes' weights, for taps (a0,b0), (a1,b0), (a0,b1), (a1,b1).
uvec4 weights4(int wa, int wb) {
  uint a1 = uint(wa), a0 = 1024u - a1, b1 = uint(wb), b0 = 1024u - b1;
  return uvec4(a0 * b0, a1 * b0, a0 * b1, a1 * b1);
}

// The (s,t) blend of camera (j, k) in 2^20 units: at most 255 * 2^20, exact in 32 bits.
uvec3 blend_st(uvec4 w, int j, int k, ivec3 s, ivec3 t) {
  return w.x * camera_pixel(j, k, s.x, t.x) + w.y * camera_pixel(j, k, s.y, t.x) +
         w.z * camera_pixel(j, k, s.x, t.y) + w.w * camera_pixel(j, k, s.y, t.y);
}

void main() {
  int x = int(gl_FragCoord.x);
  int y = u_height - 1 - int(gl_FragCoord.y);
  vec4 ra = texelFetch(u_forms, ivec2(y, 0), 0);
  float rb = texelFetch(u_forms, ivec2(y, 1), 0).r;
  vec4 ca = texelFetch(u_forms, ivec2(x, 2), 0);
  float cb = texelFetch(u_forms, ivec2(x, 3), 0).r;
  float dz = ra.x + ca.x;
  float inv = 1.0 / dz;
  float u = (ra.y + ca.y) * inv;
  float v = (ra.z + ca.z) * inv;
  float px = (ra.w + ca.w) * inv;
  float py = (rb + cb) * inv;
  bool inside = dz < 0.0 && u >= u_min.x && u <= u_max.x && v >= u_min.y && v <= u_max.y &&
                px >= u_min.z && px <= u_max.z && py >= u_min.w && py <= u_max.w;
  if (!inside) {
    out_color = vec4(u_background, 1.0);
    return;
  }
  uvec3 rgb;
#if UV_LINEAR
  ivec3 tu = tap_linear(u, u_last.x), tv = tap_linear(v, u_last.y);
#else
  int nu = tap_nearest(u, u_last.x), nv = tap_nearest(v, u_last.y);
#endif
#if ST_LINEAR
  ivec3 ts = tap_linear(px, u_last.z), tt = tap_linear(py, u_last.w);
#else
  int ns = tap_nearest(px, u_last.z), nt = tap_nearest(py, u_last.w);
#endif
#if !UV_LINEAR && !ST_LINEAR
  rgb = camera_pixel(nu, nv, ns, nt);
#elif UV_LINEAR && !ST_LINEAR
  uvec4 w = weights4(tu.z, tv.z);
  uvec3 sum = w.x * camera_pixel(tu.x, tv.x, ns, nt) + w.y * camera_pixel(tu.y, tv.x, ns, nt) +
              w.z * camera_pixel(tu.x, tv.y, ns, nt) + w.w * camera_pixel(tu.y, tv.y, ns, nt);
  rgb = (sum + (1u << 19)) >> 20;
#elif !UV_LINEAR && ST_LINEAR
  rgb = (blend_st(weights4(ts.z, tt.z), nu, nv, ts, tt) + (1u << 19)) >> 20;
#else
  // Quadrilinear: sum over the four cameras of w_uv (<= 2^20) times the (s,t) blend b (<= 255 2^20),
  // in 2^40 units. With b = bh 2^20 + blh 2^10 + bll, the sums A = sum w bh, B = sum w blh and
  // C = sum w bll each fit 32 bits (the w sum to 2^20); the total is mid 2^20 + (a rest below 2^20)
  // and rounds to (mid + 2^19) >> 20.
  uvec4 wst = weights4(ts.z, tt.z), wuv = weights4(tu.z, tv.z);
  uvec3 b[4];
  b[0] = blend_st(wst, tu.x, tv.x, ts, tt);
  b[1] = blend_st(wst, tu.y, tv.x, ts, tt);
  b[2] = blend_st(wst, tu.x, tv.y, ts, tt);
  b[3] = blend_st(wst, tu.y, tv.y, ts, tt);
  uint wc[4] = uint[4](wuv.x, wuv.y, wuv.z, wuv.w);
  uvec3 A = uvec3(0u), B = uvec3(0u), C = uvec3(0u);
  for (int i = 0; i < 4; ++i) {
    A += wc[i] * (b[i] >> 20);
    B += wc[i] * ((b[i] >> 10) & 1023u);
    C += wc[i] * (b[i] & 1023u);
  }
  uvec3 low = C + ((B & 1023u) << 10);
  uvec3 mid = A + (B >> 10) + (low >> 20);
  rgb = (mid + (1u << 19)) >> 20;
#endif
  if (g_missing) {
    out_color = vec4(u_background, 1.0);
    return;
  }
  out_color = vec4(vec3(rgb) / 255.0, 1.0);
}`;
}

const kFrameShader = `#version 300 es
precision highp float;
precision highp int;
precision highp sampler2D;
uniform sampler2D u_frame;  // rows top to bottom
uniform int u_height;
out vec4 out_color;
void main() {
  vec4 t = texelFetch(u_frame, ivec2(int(gl_FragCoord.x), u_height - 1 - int(gl_FragCoord.y)), 0);
  out_color = vec4(t.rgb, 1.0);
}`;

function compile(gl, vertex, fragment) {
  const shader = (type, source) => {
    const s = gl.createShader(type);
    gl.shaderSource(s, source);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(`shader: ${gl.getShaderInfoLog(s)}`);
    return s;
  };
  const program = gl.createProgram();
  gl.attachShader(program, shader(gl.VERTEX_SHADER, vertex));
  gl.attachShader(program, shader(gl.FRAGMENT_SHADER, fragment));
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(`program: ${gl.getProgramInfoLog(program)}`);
  const uniforms = {};
  const n = gl.getProgramParameter(program, gl.ACTIVE_UNIFORMS);
  for (let i = 0; i < n; ++i) {
    const name = gl.getActiveUniform(program, i).name;
    uniforms[name] = gl.getUniformLocation(program, name);
  }
  return { program, uniforms };
}

// Tiles of a light field in GPU memory: slots of tile_size x tile_size in the layers of a
// texture array, and the page table from (camera, tile) to slot. Grows (a larger array, the old
// layers copied on the GPU) when every slot is taken.
export class TileAtlas {
  constructor(gl, { cameras_u, cameras_v, grid, slots }) {
    this.gl = gl;
    this.cameras_u = cameras_u;
    this.cameras_v = cameras_v;
    this.grid = grid;
    const ts = grid.tile_size;
    const side = Math.min(gl.getParameter(gl.MAX_TEXTURE_SIZE), 4096);
    if (ts > side) throw new Error(`tiles of ${ts} px exceed this GPU's textures (${side} px)`);
    this.columns = Math.floor(side / ts);
    this.max_layers = gl.getParameter(gl.MAX_ARRAY_TEXTURE_LAYERS);
    const rows_needed = Math.ceil(slots / this.columns);
    this.rows = Math.min(Math.floor(side / ts), rows_needed);
    this.layers = 0;
    this.texture = null;
    this.free = [];
    this.slot_count = 0;
    this.grow(Math.ceil(rows_needed / this.rows));
    this.page_width = cameras_u * grid.tiles_x;
    this.page_height = cameras_v * grid.tiles_y;
    this.pages = new Int32Array(this.page_width * this.page_height).fill(-1);
    this.pages_texture = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, this.pages_texture);
    gl.texStorage2D(gl.TEXTURE_2D, 1, gl.R32I, this.page_width, this.page_height);
    for (const p of [gl.TEXTURE_MIN_FILTER, gl.TEXTURE_MAG_FILTER]) gl.texParameteri(gl.TEXTURE_2D, p, gl.NEAREST);
    this.pages_dirty = true;
    this.uploaded_bytes = 0;
  }

  slots_per_layer() { return this.columns * this.rows; }

  grow(layers) {
    const gl = this.gl;
    if (layers > this.max_layers) throw new Error(`the tile atlas needs ${layers} texture layers; this GPU has ${this.max_layers}`);
    const ts = this.grid.tile_size;
    const texture = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D_ARRAY, texture);
    gl.texStorage3D(gl.TEXTURE_2D_ARRAY, 1, gl.RGB8, this.columns * ts, this.rows * ts, layers);
    for (const p of [gl.TEXTURE_MIN_FILTER, gl.TEXTURE_MAG_FILTER]) gl.texParameteri(gl.TEXTURE_2D_ARRAY, p, gl.NEAREST);
    if (this.texture) {
      const fb = gl.createFramebuffer();
      gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fb);
      for (let layer = 0; layer < this.layers; ++layer) {
        gl.framebufferTextureLayer(gl.READ_FRAMEBUFFER, gl.COLOR_ATTACHMENT0, this.texture, 0, layer);
        gl.copyTexSubImage3D(gl.TEXTURE_2D_ARRAY, 0, 0, 0, layer, 0, 0, this.columns * ts, this.rows * ts);
      }
      gl.bindFramebuffer(gl.READ_FRAMEBUFFER, null);
      gl.deleteFramebuffer(fb);
      gl.deleteTexture(this.texture);
    }
    const per_layer = this.slots_per_layer();
    for (let slot = layers * per_layer - 1; slot >= this.layers * per_layer; --slot) this.free.push(slot);
    this.texture = texture;
    this.layers = layers;
    this.slot_count = layers * per_layer;
  }

  page_index(camera, tile) {
    const j = camera % this.cameras_u, k = Math.floor(camera / this.cameras_u);
    const tx = tile % this.grid.tiles_x, ty = Math.floor(tile / this.grid.tiles_x);
    return (k * this.grid.tiles_y + ty) * this.page_width + j * this.grid.tiles_x + tx;
  }

  resident(camera, tile) { return this.pages[this.page_index(camera, tile)] >= 0; }

  // Uploads one tile (raw RGB8 rows or an ImageBitmap of rect's size) into a free slot.
  store(camera, tile, rect, source) {
    const gl = this.gl;
    const index = this.page_index(camera, tile);
    let slot = this.pages[index];
    if (slot < 0) {
      if (this.free.length === 0) this.grow(Math.min(this.max_layers, this.layers * 2));
      slot = this.free.pop();
    }
    const per_layer = this.slots_per_layer();
    const layer = Math.floor(slot / per_layer), within = slot % per_layer;
    const ts = this.grid.tile_size;
    gl.bindTexture(gl.TEXTURE_2D_ARRAY, this.texture);
    const x = (within % this.columns) * ts, y = Math.floor(within / this.columns) * ts;
    if (source instanceof Uint8Array) {
      gl.texSubImage3D(gl.TEXTURE_2D_ARRAY, 0, x, y, layer, rect.width, rect.height, 1, gl.RGB, gl.UNSIGNED_BYTE, source);
    } else {
      if (source.width !== rect.width || source.height !== rect.height) {
        throw new Error(`a decoded tile is ${source.width}x${source.height}, its rectangle ${rect.width}x${rect.height}`);
      }
      gl.texSubImage3D(gl.TEXTURE_2D_ARRAY, 0, x, y, layer, rect.width, rect.height, 1, gl.RGB, gl.UNSIGNED_BYTE, source);
    }
    this.uploaded_bytes += rect.width * rect.height * 3;
    this.pages[index] = slot;
    this.pages_dirty = true;
  }

  release(camera, tile) {
    const index = this.page_index(camera, tile);
    if (this.pages[index] < 0) return;
    this.free.push(this.pages[index]);
    this.pages[index] = -1;
    this.pages_dirty = true;
  }

  // Binds the atlas to unit 1 and the page table to unit 2, uploading the table if it changed.
  bind() {
    const gl = this.gl;
    gl.activeTexture(gl.TEXTURE2);
    gl.bindTexture(gl.TEXTURE_2D, this.pages_texture);
    if (this.pages_dirty) {
      gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, this.page_width, this.page_height, gl.RED_INTEGER, gl.INT, this.pages);
      this.pages_dirty = false;
    }
    gl.activeTexture(gl.TEXTURE1);
    gl.bindTexture(gl.TEXTURE_2D_ARRAY, this.texture);
  }

  dispose() {
    this.gl.deleteTexture(this.texture);
    this.gl.deleteTexture(this.pages_texture);
    this.texture = null;
  }
}

export class Renderer {
  constructor(canvas) {
    const gl = canvas.getContext('webgl2', {
      antialias: false, alpha: false, depth: false, stencil: false, premultipliedAlpha: false,
      preserveDrawingBuffer: true,
    });
    if (!gl) throw new Error('this browser has no WebGL2');
    this.canvas = canvas;
    this.gl = gl;
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    this.programs = [0, 1, 2, 3].map((s) => compile(gl, kVertexShader, light_field_shader(s)));
    this.frame_program = compile(gl, kVertexShader, kFrameShader);
    this.vao = gl.createVertexArray();
    this.forms_texture = gl.createTexture();
    this.forms_width = 0;
    this.frame_texture = null;
    this.frame_size = [0, 0];
    this.sync_pixel = new Uint8Array(4);
  }

  // The canvas's drawing buffer is the output raster.
  resize(width, height) {
    if (this.canvas.width !== width) this.canvas.width = width;
    if (this.canvas.height !== height) this.canvas.height = height;
  }

  upload_forms(plan) {
    const gl = this.gl;
    const width = Math.max(plan.width, plan.height);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.forms_texture);
    if (width !== this.forms_width) {
      gl.deleteTexture(this.forms_texture);
      this.forms_texture = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, this.forms_texture);
      gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, width, 4);
      for (const p of [gl.TEXTURE_MIN_FILTER, gl.TEXTURE_MAG_FILTER]) gl.texParameteri(gl.TEXTURE_2D, p, gl.NEAREST);
      this.forms_width = width;
    }
    const texels = new Float32Array(width * 4 * 4);
    const rows = row_forms(plan), cols = column_forms(plan);
    for (let y = 0; y < plan.height; ++y) {
      for (let i = 0; i < 4; ++i) texels[y * 4 + i] = rows[y * 5 + i];
      texels[(width + y) * 4] = rows[y * 5 + 4];
    }
    for (let x = 0; x < plan.width; ++x) {
      for (let i = 0; i < 4; ++i) texels[(2 * width + x) * 4 + i] = cols[x * 5 + i];
      texels[(3 * width + x) * 4] = cols[x * 5 + 4];
    }
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, width, 4, gl.RGBA, gl.FLOAT, texels);
  }

  // Renders one view of the light field in `atlas` from the frame plan (kernel.js) with a scheme
  // (0..3) and a background [r, g, b].
  draw_light_field(atlas, plan, scheme, background) {
    const gl = this.gl;
    this.resize(plan.width, plan.height);
    this.upload_forms(plan);
    atlas.bind();
    const { program, uniforms: u } = this.programs[scheme];
    gl.useProgram(program);
    const b = slab_bounds(plan, scheme);
    gl.uniform1i(u.u_forms, 0);
    gl.uniform1i(u.u_atlas, 1);
    gl.uniform1i(u.u_pages, 2);
    gl.uniform1i(u.u_height, plan.height);
    gl.uniform4f(u.u_min, ...b.min);
    gl.uniform4f(u.u_max, ...b.max);
    gl.uniform4i(u.u_last, ...b.last);
    gl.uniform3f(u.u_background, background[0] / 255, background[1] / 255, background[2] / 255);
    if (u.u_cameras_u) gl.uniform1i(u.u_cameras_u, atlas.cameras_u);
    gl.uniform1i(u.u_tiles_x, atlas.grid.tiles_x);
    gl.uniform1i(u.u_tiles_y, atlas.grid.tiles_y);
    gl.uniform1i(u.u_tile_size, atlas.grid.tile_size);
    gl.uniform1i(u.u_slot_columns, atlas.columns);
    gl.uniform1i(u.u_slots_per_layer, atlas.slots_per_layer());
    this.draw();
  }

  // Shows a remote frame: raw RGB8 rows (Uint8Array) or an ImageBitmap, width x height.
  draw_frame(source, width, height) {
    const gl = this.gl;
    this.resize(width, height);
    gl.activeTexture(gl.TEXTURE3);
    if (!this.frame_texture || this.frame_size[0] !== width || this.frame_size[1] !== height) {
      if (this.frame_texture) gl.deleteTexture(this.frame_texture);
      this.frame_texture = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, this.frame_texture);
      gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGB8, width, height);
      for (const p of [gl.TEXTURE_MIN_FILTER, gl.TEXTURE_MAG_FILTER]) gl.texParameteri(gl.TEXTURE_2D, p, gl.NEAREST);
      this.frame_size = [width, height];
    }
    gl.bindTexture(gl.TEXTURE_2D, this.frame_texture);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, width, height, gl.RGB, gl.UNSIGNED_BYTE, source);
    const { program, uniforms: u } = this.frame_program;
    gl.useProgram(program);
    gl.uniform1i(u.u_frame, 3);
    gl.uniform1i(u.u_height, height);
    this.draw();
  }

  draw() {
    const gl = this.gl;
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    gl.bindVertexArray(this.vao);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  // Waits until the GPU has drawn (reading one pixel back is the one sure way in WebGL).
  finish() {
    const gl = this.gl;
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, this.sync_pixel);
  }

  // The canvas's pixels as RGB8 rows top to bottom: { width, height, pixels }.
  read_pixels() {
    const gl = this.gl;
    const width = this.canvas.width, height = this.canvas.height;
    const rgba = new Uint8Array(width * height * 4);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.readPixels(0, 0, width, height, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
    const rgb = new Uint8Array(width * height * 3);
    for (let y = 0; y < height; ++y) {
      const from = (height - 1 - y) * width * 4, to = y * width * 3;
      for (let x = 0; x < width; ++x) {
        rgb[to + 3 * x] = rgba[from + 4 * x];
        rgb[to + 3 * x + 1] = rgba[from + 4 * x + 1];
        rgb[to + 3 * x + 2] = rgba[from + 4 * x + 2];
      }
    }
    return { width, height, pixels: rgb };
  }
}
