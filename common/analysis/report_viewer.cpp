// The JavaScript of the report pages' image viewer (report.h): plain ES5, no library, no network.
#include "common/analysis/report_viewer.h"

namespace rsmref::analysis {

// The page holds <script type="application/json" id="viewer-config"> with
//   width, height: the image's pixels; base: the pictures' magnification (their image part is width·base ×
//   height·base PNG pixels; a legend strip may follow below); box: [w, h] CSS pixels of every view;
//   columns: views per grid row (0: as many as fit); legendMax: the widest a legend is shown (0: max(box, 320)); views:
//   [{id, captionHtml, image, legend (bool), alt}]: image the id of a hidden <img> holding the view's picture, legend
//   whether its strip below the image part is shown under the view, alt a second picture that space, "a", "b" or the
//   A/B button show instead (the A/B flip between test and reference); planes: [{label}] and data: the id of a <script
//   type="application/octet-stream"> holding the planes as base64 little-endian float32, plane after plane, row 0 on
//   top; validPlane: the index of the validity plane or -1; fill: open zoomed to fit the box (else at 1:1);
//   display (optional): {scale, views: {viewId: "test" | "reference"}, layers: [{name, unit}], data} for the
//   exposure slider (#ev, EV stops on top of scale, as tev) and the layer picker (#layer): data the id of a script
//   holding base64 little-endian half floats, per layer three planes of the test then three of the reference;
//   the named views then show sRGB(clamp(v · scale · 2^EV)) of the chosen layer (their PNG at EV 0 on layer 0).
// Every view shows the same pixels: one state (zoom z = CSS pixels per image pixel, centre cx, cy in image
// pixels) drawn into every canvas with nearest-neighbour sampling, a pixel grid from z >= 8, and the pixel under
// the cursor outlined in all views and read out in the table.
// Self-test (URL fragment #selftest or #selftest=X,Y): after load the page clicks, drags and hovers through its
// own event handlers and writes what every canvas shows into <pre id="selftest-result"> as JSON, so a headless
// browser's --dump-dom can check it (tests/test_cli_report.cpp).
const char* const kReportViewerJs = R"JS(
(function () {
  'use strict';
  var errors = [];
  window.addEventListener('error', function (e) { errors.push(String(e.message || e)); });
  var consoleError = console.error;
  console.error = function () {
    errors.push(Array.prototype.join.call(arguments, ' '));
    consoleError.apply(console, arguments);
  };
  var cfgNode = document.getElementById('viewer-config');
  if (!cfgNode) return;
  var cfg = JSON.parse(cfgNode.textContent);
  var W = cfg.width, H = cfg.height, base = cfg.base, boxW = cfg.box[0], boxH = cfg.box[1];
  var dpr = window.devicePixelRatio || 1;
  var fitZoom = Math.min(boxW / W, boxH / H);
  var minZoom = Math.min(base, Math.pow(2, Math.floor(Math.log(fitZoom) / Math.LN2)));
  var maxZoom = 128;
  var state = { z: cfg.fill ? fitZoom : base, cx: W / 2, cy: H / 2, hover: null, showB: false, grid: true, ev: 0,
                layer: 0 };
  var planes = [];
  (function decode() {
    var node = cfg.data ? document.getElementById(cfg.data) : null;
    if (!node) return;
    var bin = atob(node.textContent.replace(/\s+/g, ''));
    var bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    var view = new DataView(bytes.buffer), n = W * H;
    for (var p = 0; p < cfg.planes.length; p++) {
      var a = new Float32Array(n);
      for (var k = 0; k < n; k++) a[k] = view.getFloat32(4 * (p * n + k), true);
      planes.push(a);
    }
  })();

  // The exposure and layer pictures (cfg.display): half floats, decoded once.
  var disp = cfg.display || null, layerPlanes = [];
  function halfToFloat(u) {
    var sign = u & 0x8000 ? -1 : 1, e = (u >> 10) & 0x1f, f = u & 0x3ff;
    if (e === 0) return sign * f * Math.pow(2, -24);
    if (e === 31) return f ? NaN : sign * Infinity;
    return sign * (1 + f / 1024) * Math.pow(2, e - 15);
  }
  (function decodeLayers() {
    var node = disp && disp.data ? document.getElementById(disp.data) : null;
    if (!node) { disp = null; return; }
    var bin = atob(node.textContent.replace(/\s+/g, '')), n = W * H, count = bin.length / (2 * n);
    for (var p = 0; p < count; p++) {
      var a = new Float32Array(n);
      for (var k = 0; k < n; k++) {
        var at = 2 * (p * n + k);
        a[k] = halfToFloat(bin.charCodeAt(at) | (bin.charCodeAt(at + 1) << 8));
      }
      layerPlanes.push(a);
    }
  })();
  // As toneMapForDisplay (error_maps.cpp): sRGB of the clamped scaled value, rounded to a byte.
  function srgbByte(v) {
    v = isNaN(v) ? 0 : Math.min(Math.max(v, 0), 1);
    return Math.round(255 * (v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055));
  }
  function layerPicture(side) {
    var c = document.createElement('canvas');
    c.width = W;
    c.height = H;
    var ctx = c.getContext('2d'), im = ctx.createImageData(W, H), k = disp.scale * Math.pow(2, state.ev);
    var first = 6 * state.layer + (side === 'test' ? 0 : 3);
    for (var i = 0; i < W * H; i++) {
      for (var ch = 0; ch < 3; ch++) im.data[4 * i + ch] = srgbByte(layerPlanes[first + ch][i] * k);
      im.data[4 * i + 3] = 255;
    }
    ctx.putImageData(im, 0, 0);
    return c;
  }
  function updateDisplay() {
    if (!disp) return;
    var on = state.ev !== 0 || state.layer !== 0;
    views.forEach(function (v) {
      var side = disp.views[v.cfg.id];
      v.exposed = on && side ? layerPicture(side) : null;
      v.exposedAlt = on && side && v.alt ? layerPicture('reference') : null;
    });
    var t = document.getElementById('ev-text');
    if (t) t.textContent = 'EV ' + (state.ev >= 0 ? '+' : '') + state.ev + ' (x' +
                           Number((disp.scale * Math.pow(2, state.ev)).toPrecision(3)) + ')';
    var l = disp.layers[state.layer], tl = document.getElementById('readout-layer-test'),
        rl = document.getElementById('readout-layer-ref');
    if (tl) tl.textContent = 'test ' + l.name + (l.unit ? ' ' + l.unit : '');
    if (rl) rl.textContent = 'reference ' + l.name + (l.unit ? ' ' + l.unit : '');
    renderAll();
    updateReadout();
  }

  var root = document.getElementById('viewer');
  var views = [];
  var grid = document.createElement('div');
  grid.className = 'views';
  if (cfg.columns > 0) {
    grid.style.display = 'grid';
    grid.style.gridTemplateColumns = 'repeat(' + cfg.columns + ', max-content)';
  }
  root.appendChild(grid);
  cfg.views.forEach(function (v) {
    var fig = document.createElement('figure');
    fig.className = 'view';
    fig.style.maxWidth = boxW + 'px';  // a long caption wraps instead of widening the view's column
    var canvas = document.createElement('canvas');
    canvas.width = Math.round(boxW * dpr);
    canvas.height = Math.round(boxH * dpr);
    canvas.style.width = boxW + 'px';
    canvas.style.height = boxH + 'px';
    canvas.setAttribute('data-view', v.id);
    fig.appendChild(canvas);
    var cap = document.createElement('figcaption');
    cap.innerHTML = v.captionHtml;
    fig.appendChild(cap);
    var img = v.image ? document.getElementById(v.image) : null;
    // willReadFrequently: the self-test reads pixels back (and the canvases are small enough for the CPU).
    var entry = { cfg: v, canvas: canvas, ctx: canvas.getContext('2d', { willReadFrequently: true }), img: img,
                  alt: v.alt ? document.getElementById(v.alt) : null, legend: null };
    if (v.legend && img) {
      var lc = document.createElement('canvas');
      lc.className = 'legend';
      fig.appendChild(lc);
      entry.legend = lc;
    }
    views.push(entry);
    grid.appendChild(fig);
    attach(entry);
  });

  function drawLegend(v) {
    var img = v.img, top = H * base, lh = img.naturalHeight - top;
    if (lh <= 0) return;
    v.legend.width = img.naturalWidth;
    v.legend.height = lh;
    var cssW = Math.min(img.naturalWidth, cfg.legendMax > 0 ? cfg.legendMax : Math.max(boxW, 320));
    v.legend.style.width = cssW + 'px';
    v.legend.getContext('2d').drawImage(img, 0, top, img.naturalWidth, lh, 0, 0, img.naturalWidth, lh);
  }

  // Image coordinates (fractional pixels) of a point given in the view's CSS pixels, and back.
  function toImage(sx, sy) { return { x: state.cx + (sx - boxW / 2) / state.z, y: state.cy + (sy - boxH / 2) / state.z }; }
  function toView(x, y) { return { sx: boxW / 2 + (x - state.cx) * state.z, sy: boxH / 2 + (y - state.cy) * state.z }; }

  function render(v) {
    var ctx = v.ctx, z = state.z;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.imageSmoothingEnabled = false;
    ctx.fillStyle = '#101010';
    ctx.fillRect(0, 0, boxW, boxH);
    var exposed = state.showB && v.alt ? v.exposedAlt : v.exposed;
    var img = state.showB && v.alt ? v.alt : v.img;
    var o = toView(0, 0);
    if (exposed) ctx.drawImage(exposed, 0, 0, W, H, o.sx, o.sy, W * z, H * z);
    else if (img && img.naturalWidth > 0) ctx.drawImage(img, 0, 0, W * base, H * base, o.sx, o.sy, W * z, H * z);
    if (state.grid && z >= 8) {
      ctx.strokeStyle = 'rgba(128,128,128,0.45)';
      ctx.lineWidth = 1 / dpr;
      ctx.beginPath();
      var a = toImage(0, 0), b = toImage(boxW, boxH);
      for (var x = Math.max(0, Math.floor(a.x)); x <= Math.min(W, Math.ceil(b.x)); x++) {
        var sx = toView(x, 0).sx;
        ctx.moveTo(sx, Math.max(0, o.sy)); ctx.lineTo(sx, Math.min(boxH, o.sy + H * z));
      }
      for (var y = Math.max(0, Math.floor(a.y)); y <= Math.min(H, Math.ceil(b.y)); y++) {
        var sy = toView(0, y).sy;
        ctx.moveTo(Math.max(0, o.sx), sy); ctx.lineTo(Math.min(boxW, o.sx + W * z), sy);
      }
      ctx.stroke();
    }
    if (state.hover) {
      var h = toView(state.hover.x, state.hover.y), s = Math.max(z, 3);
      ctx.strokeStyle = '#00e5ff';
      ctx.lineWidth = 1;
      ctx.strokeRect(h.sx + (z - s) / 2 - 0.5, h.sy + (z - s) / 2 - 0.5, s + 1, s + 1);
    }
    v.canvas.setAttribute('data-zoom', String(z));
    v.canvas.setAttribute('data-cx', String(state.cx));
    v.canvas.setAttribute('data-cy', String(state.cy));
  }
  function renderAll() {
    views.forEach(render);
    var zt = document.getElementById('zoom-text');
    if (zt) zt.textContent = (state.z >= 1 ? state.z : '1/' + (1 / state.z)) + '\u00d7';
    var ab = document.getElementById('ab-text');
    if (ab) ab.textContent = state.showB ? 'reference' : 'test';
  }

  function clampCentre() {
    state.cx = Math.min(Math.max(state.cx, 0), W);
    state.cy = Math.min(Math.max(state.cy, 0), H);
  }
  // Zoom by factor f keeping the image point under (sx, sy) in place.
  function zoomAt(f, sx, sy) {
    var z = Math.min(maxZoom, Math.max(minZoom, state.z * f));
    if (z === state.z) return;
    var p = toImage(sx, sy);
    state.z = z;
    state.cx = p.x - (sx - boxW / 2) / z;
    state.cy = p.y - (sy - boxH / 2) / z;
    clampCentre();
    renderAll();
  }
  function reset() { state.z = base; state.cx = W / 2; state.cy = H / 2; renderAll(); }
  function fit() { state.z = cfg.fill ? fitZoom : minZoom; state.cx = W / 2; state.cy = H / 2; renderAll(); }

  function fmt(v) {
    if (!isFinite(v)) return String(v);
    if (v === 0) return '0';
    var a = Math.abs(v);
    return a >= 1e-3 && a < 1e6 ? String(Number(v.toPrecision(6))) : v.toExponential(5);
  }
  function updateReadout() {
    var table = document.getElementById('readout');
    if (!table) return;
    var px = document.getElementById('readout-pixel');
    var rows = table.querySelectorAll('td[data-plane]');
    if (!state.hover) { px.textContent = 'move the cursor over an image'; return; }
    var x = state.hover.x, y = state.hover.y, i = y * W + x;
    var valid = cfg.validPlane >= 0 && planes.length ? planes[cfg.validPlane][i] !== 0 : true;
    px.textContent = 'pixel (' + x + ', ' + y + ')' + (valid ? '' : ' - not valid (mask)');
    px.setAttribute('data-x', String(x));
    px.setAttribute('data-y', String(y));
    for (var r = 0; r < rows.length; r++) {
      var p = Number(rows[r].getAttribute('data-plane')), v = planes[p][i];
      rows[r].textContent = fmt(v);
      rows[r].setAttribute('data-exact', String(v));
      rows[r].title = String(v);
    }
    var lrows = table.querySelectorAll('td[data-layer]');
    for (var q = 0; q < lrows.length && disp; q++) {
      var f = 6 * state.layer + Number(lrows[q].getAttribute('data-layer')), vals = [];
      for (var ch = 0; ch < 3; ch++) vals.push(fmt(layerPlanes[f + ch][i]));
      lrows[q].textContent = vals[0] === vals[1] && vals[1] === vals[2] ? vals[0] : vals.join(', ');
    }
  }
  function setHover(v, sx, sy) {
    var p = toImage(sx, sy), x = Math.floor(p.x), y = Math.floor(p.y);
    var h = x >= 0 && y >= 0 && x < W && y < H ? { x: x, y: y } : null;
    var same = (h && state.hover && h.x === state.hover.x && h.y === state.hover.y) || (!h && !state.hover);
    state.hover = h;
    if (!same) { renderAll(); updateReadout(); }
  }

  function local(v, e) {
    var r = v.canvas.getBoundingClientRect();
    return { sx: (e.clientX - r.left) * boxW / r.width, sy: (e.clientY - r.top) * boxH / r.height };
  }
  function attach(v) {
    var drag = null;
    v.canvas.addEventListener('mousedown', function (e) {
      if (e.button !== 0) return;
      var p = local(v, e);
      drag = { sx: p.sx, sy: p.sy, cx: state.cx, cy: state.cy, moved: false };
      e.preventDefault();
    });
    window.addEventListener('mousemove', function (e) {
      if (!drag || drag.up) return;
      var p = local(v, e), dx = p.sx - drag.sx, dy = p.sy - drag.sy;
      if (!drag.moved && Math.abs(dx) + Math.abs(dy) < 3) return;
      drag.moved = true;
      state.cx = drag.cx - dx / state.z;
      state.cy = drag.cy - dy / state.z;
      clampCentre();
      renderAll();
    });
    // A click follows the mouseup of a press on the canvas: it zooms unless the press was a drag.
    window.addEventListener('mouseup', function () { if (drag) drag.up = true; });
    v.canvas.addEventListener('mousemove', function (e) { var p = local(v, e); setHover(v, p.sx, p.sy); });
    v.canvas.addEventListener('mouseleave', function () { state.hover = null; renderAll(); updateReadout(); });
    v.canvas.addEventListener('click', function (e) {
      if (drag && drag.moved) { drag = null; return; }
      drag = null;
      var p = local(v, e);
      zoomAt(e.shiftKey ? 0.5 : 2, p.sx, p.sy);
      setHover(v, p.sx, p.sy);
    });
    v.canvas.addEventListener('contextmenu', function (e) {
      e.preventDefault();
      var p = local(v, e);
      zoomAt(0.5, p.sx, p.sy);
    });
    v.canvas.addEventListener('wheel', function (e) {
      e.preventDefault();
      var p = local(v, e);
      zoomAt(e.deltaY < 0 ? 2 : 0.5, p.sx, p.sy);
    }, { passive: false });
  }
  function button(id, fn) { var b = document.getElementById(id); if (b) b.addEventListener('click', fn); }
  button('zoom-in', function () { zoomAt(2, boxW / 2, boxH / 2); });
  button('zoom-out', function () { zoomAt(0.5, boxW / 2, boxH / 2); });
  button('zoom-reset', reset);
  button('zoom-fit', fit);
  button('ab-flip', function () { state.showB = !state.showB; renderAll(); });
  var evInput = document.getElementById('ev'), layerInput = document.getElementById('layer');
  function setEv(ev) { state.ev = ev; if (evInput) evInput.value = String(ev); updateDisplay(); }
  function setLayer(i) { state.layer = i; if (layerInput) layerInput.value = String(i); updateDisplay(); }
  if (evInput) evInput.addEventListener('input', function () { setEv(Number(evInput.value)); });
  if (layerInput) layerInput.addEventListener('change', function () { setLayer(Number(layerInput.value)); });
  button('ev-reset', function () { setEv(0); });
  var gridBox = document.getElementById('grid-toggle');
  if (gridBox) gridBox.addEventListener('change', function () { state.grid = gridBox.checked; renderAll(); });
  document.addEventListener('keydown', function (e) {
    if (e.target && (e.target.tagName === 'INPUT' || e.target.tagName === 'TEXTAREA')) return;
    if (e.key === ' ' || e.key === 'a' || e.key === 'b') { e.preventDefault(); state.showB = !state.showB; renderAll(); }
    else if (e.key === '+' || e.key === '=') zoomAt(2, boxW / 2, boxH / 2);
    else if (e.key === '-') zoomAt(0.5, boxW / 2, boxH / 2);
    else if (e.key === '0') reset();
    else if (disp && (e.key === 'e' || e.key === 'E')) setEv(state.ev + (e.key === 'e' ? 0.5 : -0.5));
  });

  // --- self-test -------------------------------------------------------------------------------------------
  // Dispatches a mouse event at the view point (sx, sy); a MouseEvent's client coordinates are whole pixels, so
  // it returns the view point the handlers actually see.
  function clientOf(target, sx, sy) {
    var r = target.getBoundingClientRect();
    var clientX = Math.round(r.left + sx * r.width / boxW), clientY = Math.round(r.top + sy * r.height / boxH);
    return { clientX: clientX, clientY: clientY,
             local: [(clientX - r.left) * boxW / r.width, (clientY - r.top) * boxH / r.height] };
  }
  function fire(target, type, sx, sy, extra) {
    var c = clientOf(target, sx, sy);
    var init = { bubbles: true, cancelable: true, view: window, button: 0, buttons: 0, clientX: c.clientX,
                 clientY: c.clientY };
    for (var k in extra || {}) init[k] = extra[k];
    target.dispatchEvent(type === 'wheel' ? new WheelEvent(type, init) : new MouseEvent(type, init));
    return c.local;
  }
  function pixelAt(p) { var q = toImage(p[0], p[1]); return [Math.floor(q.x), Math.floor(q.y)]; }
  // What every view shows at the given offsets (CSS pixels in the view): the image pixel by the view's own
  // recorded transform, and the colour its canvas holds there.
  function snapshot(offsets) {
    return views.map(function (v) {
      var z = Number(v.canvas.getAttribute('data-zoom')), cx = Number(v.canvas.getAttribute('data-cx')),
          cy = Number(v.canvas.getAttribute('data-cy'));
      return { view: v.cfg.id, zoom: z, cx: cx, cy: cy, samples: offsets.map(function (o) {
        // The canvas pixel sampled and the image point at its centre (fx, fy; nearest-neighbour sampling is
        // ambiguous where that lies on a pixel edge).
        var px = Math.floor(o[0] * dpr), py = Math.floor(o[1] * dpr);
        var fx = cx + ((px + 0.5) / dpr - boxW / 2) / z, fy = cy + ((py + 0.5) / dpr - boxH / 2) / z;
        var x = Math.floor(fx), y = Math.floor(fy);
        var d = v.ctx.getImageData(px, py, 1, 1).data;
        return { sx: o[0], sy: o[1], x: x, y: y, fx: fx, fy: fy, rgb: [d[0], d[1], d[2]] };
      }) };
    });
  }
  function overflow() {
    var limit = document.documentElement.clientWidth, bad = [];
    var all = document.body.getElementsByTagName('*');
    for (var i = 0; i < all.length; i++) {
      var el = all[i], r = el.getBoundingClientRect();
      if (r.width === 0 || r.right <= limit + 0.5) continue;
      var inScroller = false;
      for (var a = el.parentElement; a && a !== document.body; a = a.parentElement) {
        var ov = getComputedStyle(a).overflowX;
        if (ov === 'auto' || ov === 'scroll' || ov === 'hidden') { inScroller = true; break; }
      }
      if (!inScroller) bad.push(el.tagName.toLowerCase() + (el.id ? '#' + el.id : '') + ' right=' + Math.round(r.right));
    }
    return { clientWidth: limit, scrollWidth: document.documentElement.scrollWidth, elements: bad };
  }
  function selfTest(arg) {
    var res = { views: views.length, base: base, box: [boxW, boxH], width: W, height: H };
    // The pixel to read out (default: the centre), and the centre of it in a view at the current state.
    var rx = Math.floor(W / 2), ry = Math.floor(H / 2);
    if (arg) { var xy = arg.split(','); rx = Number(xy[0]); ry = Number(xy[1]); }
    var target = views[views.length - 1];
    // 1. Click-to-zoom on the last view at pixel (rx, ry): the pixel under the click stays under it.
    var c = toView(rx + 0.5, ry + 0.5), z0 = state.z;
    var at = clientOf(target.canvas, c.sx, c.sy).local, clicked = pixelAt(at);  // before the zoom
    fire(target.canvas, 'click', at[0], at[1]);
    res.zoom = { before: z0, click: at, clickedPixel: clicked, pixel: [rx, ry],
                 after: snapshot([at, [boxW / 2 + 0.5, boxH / 2 + 0.5], [6, 6]]) };
    // 2. Three wheel steps at the pixel's centre (to the pixel grid), then a drag of the first view by (30, 20).
    for (var k = 0; k < 3; k++) {
      var w = toView(rx + 0.5, ry + 0.5);
      fire(target.canvas, 'wheel', w.sx, w.sy, { deltaY: -100 });
    }
    var s0 = toView(rx + 0.5, ry + 0.5), first = views[0].canvas;
    var start = fire(first, 'mousedown', s0.sx, s0.sy, { buttons: 1 });
    var startPixel = pixelAt(start);
    fire(first, 'mousemove', start[0] + 15, start[1] + 10, { buttons: 1 });
    var end = fire(first, 'mousemove', start[0] + 30, start[1] + 20, { buttons: 1 });
    fire(first, 'mouseup', end[0], end[1]);
    res.pan = { start: start, startPixel: startPixel, end: end, zoom: state.z,
                after: snapshot([end, [boxW / 2 + 0.5, boxH / 2 + 0.5], [boxW / 4, boxH / 4]]) };
    // 3. Hover the pixel in the first view and read the table.
    var h = toView(rx + 0.5, ry + 0.5);
    fire(first, 'mousemove', h.sx, h.sy);  // at 16x or more the rounding of the event stays inside the pixel
    var cells = document.querySelectorAll('#readout td[data-plane]');
    var px = document.getElementById('readout-pixel');
    res.readout = { x: px ? Number(px.getAttribute('data-x')) : null, y: px ? Number(px.getAttribute('data-y')) : null,
                    text: px ? px.textContent : null, values: [] };
    for (var i = 0; i < cells.length; i++)
      res.readout.values.push({ label: cells[i].getAttribute('data-label'), text: cells[i].textContent,
                                exact: cells[i].getAttribute('data-exact') });
    // 4. Exposure and layer (cfg.display): EV +1 through the slider's own event, then the last layer through the
    // picker's; what the first view shows at three pixels, with the scale, so the test can recompute the colours.
    if (disp && evInput && layerInput) {
      var probe = [[Math.floor(W / 4), Math.floor(H / 4)], [rx, ry], [Math.floor(3 * W / 4), Math.floor(3 * H / 4)]];
      var shows = function () {
        state.z = fitZoom; state.cx = W / 2; state.cy = H / 2; renderAll();  // every probe in view
        return snapshot(probe.map(function (p) { var t = toView(p[0] + 0.5, p[1] + 0.5); return [t.sx, t.sy]; }))[0];
      };
      evInput.value = '1';
      evInput.dispatchEvent(new Event('input', { bubbles: true }));
      var evShown = shows();
      layerInput.value = String(disp.layers.length - 1);
      layerInput.dispatchEvent(new Event('change', { bubbles: true }));
      var layerShown = shows();
      res.display = { scale: disp.scale, ev: state.ev, layer: disp.layers[state.layer].name,
                      layers: disp.layers.map(function (l) { return l.name; }), evShown: evShown,
                      layerShown: layerShown, evText: document.getElementById('ev-text').textContent };
      var hv = toView(rx + 0.5, ry + 0.5);
      fire(first, 'mousemove', hv.sx, hv.sy);
      var lt = document.querySelector('#readout td[data-layer="0"]');
      res.display.readoutLayer = lt ? lt.textContent : null;
      setEv(0);
      setLayer(0);
    }
    res.overflow = overflow();
    res.errors = errors;
    var out = document.getElementById('selftest-result');
    if (!out) { out = document.createElement('pre'); out.id = 'selftest-result'; document.body.appendChild(out); }
    out.textContent = JSON.stringify(res);
  }

  function start() {
    views.forEach(function (v) { if (v.legend) drawLegend(v); });
    renderAll();
    updateReadout();
    var m = /^#selftest(?:=(\d+,\d+))?$/.exec(location.hash);
    if (m) {
      try { selfTest(m[1]); } catch (e) { errors.push('self-test: ' + e); var o = document.createElement('pre');
        o.id = 'selftest-result'; o.textContent = JSON.stringify({ errors: errors }); document.body.appendChild(o); }
    }
  }
  if (document.readyState === 'complete') start(); else window.addEventListener('load', start);
})();
)JS";

}  // namespace rsmref::analysis
