// aibo-dash page: one WebSocket (/ws) brings a snapshot, then every update.
// Everything is drawn here with the DOM and <canvas>; nothing is fetched from
// elsewhere.
'use strict';

const S = {};            // latest value of every kind (as in /api/snapshot)
const actionNames = {};  // action id -> name, from whatever names an action
let messages = 0, dropped = 0, scheduled = false;
const dirty = new Set();  // kinds changed since the last render

const $ = (id) => document.getElementById(id);
const num = (v) => (v === undefined || v === null || v === '' ? NaN : Number(v));
const text = (id, v) => { const e = $(id); if (e && e.textContent !== String(v)) e.textContent = v; };
const shortEnum = (v, prefix) => (typeof v === 'string' ? v.replace(prefix, '').toLowerCase() : '–');
const fmt = (v, d = 3) => (Number.isFinite(num(v)) ? Number(num(v).toFixed(d)).toString() : '–');
// An estimate shown to d places always (0.90, as aiboctl prints it), not trimmed.
const fixed = (v, d) => (Number.isFinite(num(v)) ? num(v).toFixed(d) : '–');

function learnNames(actions) {
  for (const a of actions || []) if (a && a.action) actionNames[a.action.id] = a.action.name;
}

// --- live connection -------------------------------------------------------
function connect() {
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  const ws = new WebSocket(`${proto}//${location.host}/ws`);
  ws.onopen = () => { setAttr('page-link', 'connected', true); text('page-link', 'page: live'); };
  ws.onclose = () => {
    setAttr('page-link', 'connected', false);
    text('page-link', 'page: reconnecting…');
    setTimeout(connect, 1000);
  };
  ws.onmessage = (m) => {
    let msg;
    try { msg = JSON.parse(m.data); } catch (e) { return; }
    messages++;
    apply(msg.type, msg.data);
    schedule(msg.type);
  };
}

const LISTS = { rewards: 50, faults: 20, ambiguities: 20 };
function apply(type, data) {
  if (type === 'snapshot') {
    for (const k of Object.keys(S)) delete S[k];
    Object.assign(S, data);
  } else if (type === 'dropped') {
    dropped += num(data.count) || 0;
  } else if (type in LISTS) {
    S[type] = (S[type] || []).concat([data]).slice(-LISTS[type]);
  } else {
    S[type] = data;
  }
}

function schedule(kind = 'snapshot') {
  dirty.add(kind);
  if (scheduled) return;
  scheduled = true;
  setTimeout(() => {
    scheduled = false;
    const kinds = new Set(dirty);
    dirty.clear();
    render(kinds);
  }, 0);
}

function setAttr(id, name, v) { const e = $(id); if (e) e.dataset[name] = String(v); }

// --- rendering --------------------------------------------------------------
// What to redraw for each kind of update; a snapshot (or a resize) redraws all.
const RENDERERS = [
  [['link'], () => renderLink()],
  [['status', 'params'], () => renderStatus()],
  [['frame'], () => renderSensors()],
  [['policy', 'policy_status', 'state'], () => renderState()],
  [['policy', 'action'], () => renderAction()],
  [['policy'], () => drawQChart()],
  [['rewards'], () => renderRewards()],
  [['faults'], () => renderFaults()],
  [['ambiguities'], () => renderAmbiguities()],
  [['dreaming'], () => renderDreaming()],
  [['episodes'], () => drawCurve()],
  [['yard'], () => drawYard()],
];

function render(kinds) {
  text('messages', messages);
  text('dropped', dropped ? ` · dropped ${dropped}` : '');
  const all = kinds.has('snapshot');
  for (const [on, draw] of RENDERERS) {
    if (all || on.some((k) => kinds.has(k))) draw();
  }
}

function renderLink() {
  const l = S.link;
  if (!l) return;
  setAttr('link', 'connected', !!l.connected);
  if (l.connected) text('link', `aibod ${l.address}`);
  else text('link', `aibod ${l.address}: ${l.error || 'unreachable'}` +
    (num(l.retry_in_ms) > 0 ? ` · retry in ${(num(l.retry_in_ms) / 1000).toFixed(1)} s` : ''));
}

function renderStatus() {
  const s = S.status;
  if (!s) return;
  text('mode', s.mode || '–');
  document.body.dataset.mode = s.mode || '';
  for (const b of document.querySelectorAll('.mode-btn')) {
    b.classList.toggle('current', b.dataset.mode === s.mode);
  }
  setAttr('robot', 'linked', !!s.robot_linked);
  text('robot', s.robot_linked ? `robot: ${s.robot_peer || 'linked'}` : (s.robot_lost ? 'robot: lost' : 'robot: not linked'));
  text('episode', s.episode);
  text('step', s.step);
  text('steps-total', s.steps_total);
  text('table-states', s.table_states);
  text('teleop', s.teleop_holder || 'nobody');
  text('store', s.store_health || '–');
  text('uptime', `${Math.round(num(s.uptime_s))} s`);
  text('count-rc', s.remote_control_entries);
  text('count-pos', s.positive_final_entries);
  text('count-neg', s.negative_final_entries);
  const c = s.person;
  if (c) text('person', `person's consistency ${fixed(c.consistency, 2)} (${c.disagreements} of ${c.repeated_judgements} repeated judgements disagreed)`);
  const p = S.params;
  if (p) text('params', `α ${fmt(p.alpha)} γ ${fmt(p.gamma)} λ ${fmt(p.lambda)} β ${fmt(p.beta)} r_rc ${fmt(p.remote_control_reward)} memory ${p.memory_length ?? '–'} actions`);
}

function renderSensors() {
  const e = S.frame;
  if (!e || !e.frame) return;
  const f = e.frame;
  text('frame-seq', `frame ${f.seq} · robot ${fmt(num(f.robot_time_ms) / 1000, 1)} s`);
  const table = $('sensors');
  const values = f.values || [];
  if (table.rows.length !== values.length) {
    table.innerHTML = '';
    for (const v of values) {
      const r = table.insertRow();
      r.insertCell().outerHTML = '<th></th>';
      r.insertCell();
    }
  }
  values.forEach((v, i) => {
    const r = table.rows[i];
    r.cells[0].textContent = v.name;
    const value = v.raw !== undefined ? v.raw : v.real !== undefined ? fmt(v.real) : `“${v.unparsed}”`;
    if (r.cells[1].textContent !== String(value)) r.cells[1].textContent = value;
    r.dataset.sensor = v.name;
  });
}

function renderState() {
  const p = S.policy;
  const e = S.state;
  const ps = S.policy_status;
  const stale = ps && !ps.current ? ps.error : '';
  text('policy-note', stale ? `now: ${stale} (showing the last state's policy)` : '');
  if (p) {
    learnNames(p.actions);
    text('state-id', p.state);
    text('state-bins', (p.bins || []).join(' · ') || '–');
    text('memory', (p.memory || []).map((id) => actionNames[id] || `#${id}`).join(' ← ') || 'empty');
    text('visited', p.visited ? 'yes' : 'no (new state)');
  }
  if (e && e.state) {
    const st = e.state;
    text('state-change', `${st.previous} → ${st.state}` + (st.transition ? ` · TD error ${fmt(st.td_error)}` : ' · world changed while waiting'));
  }
}

function renderAction() {
  const e = S.action;
  const p = S.policy;
  if (e && e.action) {
    const a = e.action;
    if (a.action) actionNames[a.action.id] = a.action.name;
    text('action-name', a.action ? a.action.name : '–');
    const source = shortEnum(a.source, 'ACTION_SOURCE_');
    text('action-source', source === 'person' ? 'chosen by a person' : source === 'policy' ? 'chosen by the policy' : source);
    setAttr('action-source', 'source', source);
    text('action-seq', a.command_id);
  }
  if (p) {
    text('greedy', p.greedy ? p.greedy.name : '–');
    text('explanation', p.explanation || '');
  }
}

// Redraws list `id` from the newest entries of S[id] (newest first) when it
// changed; `item(entry, li)` fills one line.
function renderList(id, emptyText, item) {
  const list = $(id);
  const items = (S[id] || []).slice().reverse();
  const key = items.length ? items[0].seq + ':' + items.length : 'none';
  if (list.dataset.key === key) return;
  list.dataset.key = key;
  list.innerHTML = items.length ? '' : `<span class="empty">${emptyText}</span>`;
  for (const e of items) {
    const li = document.createElement('li');
    item(e, li);
    list.appendChild(li);
  }
}

function renderRewards() {
  renderList('rewards', 'none yet', (e, li) => {
    const r = e.reward || {};
    const kind = shortEnum(r.kind, 'REWARD_KIND_').replace(/_/g, ' ');
    const value = num(r.value) > 0 ? `+${fmt(r.value, 2)}` : fmt(r.value, 2);
    li.textContent = `${value} ${kind} · ${r.cause || '–'} · state ${r.state} · episode ${r.episode}`;
    li.className = num(r.value) > 0 ? 'pos' : num(r.value) < 0 ? 'neg' : '';
  });
}

function renderFaults() {
  renderList('faults', 'none', (e, li) => {
    const f = e.fault || {};
    li.textContent = `${f.what}: ${f.message}`;
  });
}

// Feedback that made a state two-sided: praised and scolded, so the robot
// cannot tell the situations apart; `aiboctl why --ambiguous` has the details.
function renderAmbiguities() {
  renderList('ambiguities', 'none', (e, li) => {
    const a = e.ambiguity || {};
    const entry = a.entry || {};
    li.textContent = `state ${entry.state} (entry ${entry.id}): praised ${entry.positive || 0}×, scolded ${entry.negative || 0}× · episode ${a.episode}`;
    li.title = a.message || '';
    li.className = 'neg';
  });
}

function renderDreaming() {
  const e = S.dreaming;
  if (!e || !e.dreaming) return;
  const d = e.dreaming;
  $('dream-bar').style.width = `${Math.round(100 * Math.min(1, num(d.fraction) || 0))}%`;
  let t = `${d.phase || 'dreaming'} · ${Math.round(100 * (num(d.fraction) || 0))}% · pass ${d.sweep} · ${d.updates} updates · largest change ${fmt(d.max_change, 4)}`;
  if (!d.done && num(d.eta_s) > 0) t += ` · ${Math.round(num(d.eta_s))} s to go`;
  if (d.done && d.phase !== 'installed') t += d.installed ? ' · installed' : ' · the live table is unchanged';
  text('dream-text', t);
}

// --- canvases ---------------------------------------------------------------
function canvas2d(id, cssHeight) {
  const c = $(id);
  const ratio = window.devicePixelRatio || 1;
  const w = Math.max(200, c.clientWidth || c.width);
  const h = cssHeight;
  if (c.width !== Math.round(w * ratio) || c.height !== Math.round(h * ratio)) {
    c.width = Math.round(w * ratio);
    c.height = Math.round(h * ratio);
  }
  c.style.height = `${h}px`;
  const g = c.getContext('2d');
  g.setTransform(ratio, 0, 0, ratio, 0, 0);
  g.clearRect(0, 0, w, h);
  g.font = '12px system-ui, sans-serif';
  return { g, w, h };
}

const colours = {};
const css = (name) => {
  if (!(name in colours)) colours[name] = getComputedStyle(document.documentElement).getPropertyValue(name).trim();
  return colours[name];
};

// Q-values (centred on zero) and probabilities, one row per action.
function drawQChart() {
  const p = S.policy;
  const actions = p ? p.actions || [] : [];
  const row = 18;
  const { g, w, h } = canvas2d('qchart', Math.max(40, actions.length * row + 24));
  if (!actions.length) {
    g.fillStyle = css('--muted');
    g.fillText('no policy yet: waiting for the robot\'s first state', 8, 20);
    return;
  }
  const labelW = Math.max(...actions.map((a) => g.measureText(a.action ? a.action.name : '?').width)) + 12, gap = 12;
  const qW = (w - labelW - gap) * 0.55, pW = (w - labelW - gap) - qW - gap;
  const qX = labelW, pX = labelW + qW + gap;
  const maxQ = Math.max(1e-6, ...actions.map((a) => Math.abs(num(a.q) || 0)));
  const zero = qX + qW / 2;
  const greedy = p.greedy ? p.greedy.id : -1;
  g.strokeStyle = css('--line');
  g.beginPath(); g.moveTo(zero, 0); g.lineTo(zero, actions.length * row); g.stroke();
  actions.forEach((a, i) => {
    const y = i * row;
    const id = a.action ? a.action.id : -1;
    g.fillStyle = id === greedy ? css('--g') : css('--ink');
    g.textBaseline = 'middle';
    g.textAlign = 'right';
    g.fillText(a.action ? a.action.name : '?', labelW - 6, y + row / 2);
    const q = num(a.q) || 0;
    const len = (q / maxQ) * (qW / 2 - 2);
    g.fillStyle = id === greedy ? css('--g') : css('--q');
    g.fillRect(len >= 0 ? zero : zero + len, y + 3, Math.abs(len), row - 6);
    g.fillStyle = css('--p');
    const prob = Math.max(0, Math.min(1, num(a.probability) || 0));
    g.fillRect(pX, y + 3, prob * (pW - 40), row - 6);
    g.fillStyle = css('--ink');
    g.textAlign = 'left';
    g.fillText(fmt(prob, 2), pX + prob * (pW - 40) + 4, y + row / 2);
    g.textAlign = q >= 0 ? 'right' : 'left';
    g.fillStyle = css('--muted');
    g.fillText(fmt(q, 2), q >= 0 ? zero - 4 : zero + 4, y + row / 2);
  });
  g.textAlign = 'center';
  g.fillStyle = css('--muted');
  g.fillText(`Q (±${fmt(maxQ, 2)})`, zero, actions.length * row + 12);
  g.fillText('probability', pX + (pW - 40) / 2, actions.length * row + 12);
}

// Success (1) or not (0) per finished episode, and the success rate per round.
function drawCurve() {
  const eps = ((S.episodes && S.episodes.episodes) || []).filter((e) => e.finished);
  const { g, w, h } = canvas2d('curve', 180);
  const size = Math.max(1, Math.min(50, num($('round-size').value) || 5));
  const left = 42, right = 8, top = 10, bottom = 24;
  const pw = w - left - right, ph = h - top - bottom;
  g.strokeStyle = css('--line');
  g.fillStyle = css('--muted');
  g.textAlign = 'right';
  g.textBaseline = 'middle';
  for (const f of [0, 0.5, 1]) {
    const y = top + ph * (1 - f);
    g.beginPath(); g.moveTo(left, y); g.lineTo(w - right, y); g.stroke();
    g.fillText(`${f * 100}%`, left - 4, y);
  }
  if (!eps.length) {
    g.textAlign = 'left';
    g.fillText('no finished episodes yet', left + 8, top + ph / 2);
    text('curve-text', '');
    return;
  }
  const x = (i) => left + (eps.length === 1 ? pw / 2 : (i / (eps.length - 1)) * pw);
  const ok = eps.map((e) => e.outcome === 'OUTCOME_SUCCESS');
  eps.forEach((e, i) => {
    g.fillStyle = ok[i] ? css('--g') : e.outcome === 'OUTCOME_FAILURE' ? css('--bad') : css('--muted');
    g.beginPath();
    g.arc(x(i), top + ph * (ok[i] ? 0 : 1), 3, 0, 2 * Math.PI);
    g.fill();
  });
  const rounds = [];
  for (let i = 0; i < eps.length; i += size) {
    const part = ok.slice(i, i + size);
    rounds.push({ mid: i + (part.length - 1) / 2, rate: part.filter(Boolean).length / part.length });
  }
  g.strokeStyle = css('--q');
  g.lineWidth = 2;
  g.beginPath();
  rounds.forEach((r, i) => {
    const px = x(r.mid), py = top + ph * (1 - r.rate);
    if (i === 0) g.moveTo(px, py); else g.lineTo(px, py);
  });
  g.stroke();
  g.lineWidth = 1;
  g.fillStyle = css('--q');
  for (const r of rounds) { g.beginPath(); g.arc(x(r.mid), top + ph * (1 - r.rate), 3.5, 0, 2 * Math.PI); g.fill(); }
  g.fillStyle = css('--muted');
  g.textAlign = 'center';
  g.textBaseline = 'alphabetic';
  g.fillText(`episodes ${eps[0].id} … ${eps[eps.length - 1].id}`, left + pw / 2, h - 6);
  const last = rounds[rounds.length - 1];
  text('curve-text', `· ${ok.filter(Boolean).length} of ${eps.length} succeeded · last round ${Math.round(last.rate * 100)}%`);
}

// The dog yard from the simulator's ground truth: three walls, the open side
// at the bottom, the robot (heading and head pan) and the pink ball.
function drawYard() {
  const y = S.yard;
  const { g, w } = canvas2d('yard', 300);
  const size = Math.min(w, 300);
  const ox = (w - size) / 2;
  if (!y) {
    g.fillStyle = css('--muted');
    g.fillText('no simulator attached (aibo-dash --sim ADDR)', ox + 8, 20);
    text('yard-text', '');
    return;
  }
  const W = num(y.width_m) || 1.5, D = num(y.depth_m) || 1.5;
  const m = 18, scale = (size - 2 * m) / Math.max(W, D);
  const px = (xm) => ox + m + xm * scale;
  const py = (ym) => m + (D - ym) * scale;
  g.fillStyle = '#f7f3ea';
  g.fillRect(px(0), py(D), W * scale, D * scale);
  g.strokeStyle = '#444';
  g.lineWidth = 4;
  g.beginPath(); g.moveTo(px(0), py(0)); g.lineTo(px(0), py(D)); g.lineTo(px(W), py(D)); g.lineTo(px(W), py(0)); g.stroke();
  g.lineWidth = 1;
  g.setLineDash([4, 4]);
  g.beginPath(); g.moveTo(px(0), py(0)); g.lineTo(px(W), py(0)); g.stroke();
  g.setLineDash([]);
  g.fillStyle = css('--muted');
  g.textAlign = 'center';
  g.fillText('open side', px(W / 2), py(0) + 13);
  if (!y.connected || !y.truth) {
    g.fillText(`simulator unreachable: ${y.error || ''}`.slice(0, 48), px(W / 2), py(D / 2));
    text('yard-text', 'offline');
    return;
  }
  const t = y.truth;
  if (t.ball_present && t.ball) {
    g.fillStyle = css('--ball');
    g.beginPath(); g.arc(px(num(t.ball.x_m) || 0), py(num(t.ball.y_m) || 0), Math.max(4, 0.04 * scale), 0, 2 * Math.PI); g.fill();
  }
  const pose = t.pose || {};
  const rx = px(num(pose.x_m) || 0), ry = py(num(pose.y_m) || 0);
  const heading = num(pose.heading_rad) || 0, pan = num(pose.head_pan_rad) || 0;
  const r = 0.11 * scale;
  g.fillStyle = 'rgba(59,111,216,0.25)';
  g.strokeStyle = css('--q');
  g.lineWidth = 2;
  g.beginPath(); g.arc(rx, ry, r, 0, 2 * Math.PI); g.fill(); g.stroke();
  g.beginPath(); g.moveTo(rx, ry); g.lineTo(rx + Math.cos(heading) * r * 1.6, ry - Math.sin(heading) * r * 1.6); g.stroke();
  g.strokeStyle = t.ball_visible ? css('--ball') : css('--p');
  g.lineWidth = 1;
  g.setLineDash([3, 3]);
  g.beginPath(); g.moveTo(rx, ry); g.lineTo(rx + Math.cos(heading + pan) * r * 3, ry - Math.sin(heading + pan) * r * 3); g.stroke();
  g.setLineDash([]);
  text('yard-text', `${t.posture || ''} · ${t.running_action || 'still'} · x ${fmt(pose.x_m, 2)} y ${fmt(pose.y_m, 2)} m` +
    (t.ball_visible ? ' · sees the ball' : ''));
}

// --- mode buttons -----------------------------------------------------------
async function setMode(mode) {
  const msg = $('mode-msg');
  const token = $('token').value.trim();
  sessionStorage.setItem('aibo-dash-token', token);
  const headers = { 'Content-Type': 'application/json' };
  if (token) headers.Authorization = `Bearer ${token}`;
  msg.className = 'small msg';
  msg.textContent = `switching to ${mode}…`;
  try {
    const r = await fetch('/api/mode', { method: 'POST', headers, body: JSON.stringify({ mode }) });
    const body = await r.json().catch(() => ({}));
    if (r.ok) {
      msg.className = 'small msg ok';
      msg.textContent = `mode ${body.mode} (was ${body.previous})`;
    } else {
      msg.className = 'small msg error';
      msg.textContent = `${body.code || r.status}: ${body.error || r.statusText}`;
    }
  } catch (e) {
    msg.className = 'small msg error';
    msg.textContent = `cannot reach the dashboard: ${e}`;
  }
}

for (const b of document.querySelectorAll('.mode-btn')) b.addEventListener('click', () => setMode(b.dataset.mode));
$('token').value = sessionStorage.getItem('aibo-dash-token') || '';
$('round-size').addEventListener('input', () => schedule('episodes'));
window.addEventListener('resize', () => schedule('snapshot'));
connect();
