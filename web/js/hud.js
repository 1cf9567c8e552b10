// The heads-up display: frames per second, the last frame's time split (the C++ FrameCost:
// render, transfer, queue, server), bytes received and, on demand, the cache's hits and how
// prefetch fared. Text only, from Session.counters().

import { kSchemeNames } from './kernel.js';

const ms = (v) => (v === null || v === undefined ? '–' : `${v.toFixed(1)}`);

export function format_bytes(n) {
  if (n >= 1e9) return `${(n / 1e9).toFixed(2)} GB`;
  if (n >= 1e6) return `${(n / 1e6).toFixed(2)} MB`;
  if (n >= 1e3) return `${(n / 1e3).toFixed(1)} kB`;
  return `${n} B`;
}

// The HUD's lines for a counters() snapshot.
export function hud_lines(c) {
  const lines = [];
  const encoding = c.model === 'remote' ? ` · ${c.frame_encoding} frames` : '';
  lines.push(`${c.model} · ${kSchemeNames[c.scheme]} · ${c.width}×${c.height} · ${c.dataset || 'no dataset'}${encoding}`);
  lines.push(`${c.fps.toFixed(1)} fps · ${c.frames} frames · first frame ${c.first_frame_ms === null ? '–' : `${c.first_frame_ms.toFixed(0)} ms`}` +
             (c.superseded ? ` · ${c.superseded} views superseded` : ''));
  const f = c.last;
  lines.push(f ? `frame ${ms(f.total_ms)} ms: render ${ms(f.render_ms)} · transfer ${ms(f.transfer_ms)} · queue ${ms(f.queue_ms)} · server ${ms(f.server_ms)}`
               : 'frame –');
  const per_frame = c.frames > 0 ? c.totals.bytes / c.frames : 0;
  const setup = c.setup && c.setup.bytes ? `setup ${format_bytes(c.setup.bytes)} in ${c.setup.total_ms.toFixed(0)} ms, ` : '';
  lines.push(`received ${format_bytes(c.run_bytes)}: ${setup}${format_bytes(per_frame)}/frame`);
  if (c.cache) {
    const demanded = c.cache.hits + c.cache.misses;
    const rate = demanded ? ` (${((100 * c.cache.hits) / demanded).toFixed(0)}%)` : '';
    lines.push(`cache ${c.cache.hits} hits · ${c.cache.misses} misses${rate} · prefetched ${c.cache.prefetched}, used ${c.cache.prefetch_used}, wasted ${c.cache.prefetch_wasted}`);
  }
  if (!c.connected) lines.push('not connected');
  return lines;
}
