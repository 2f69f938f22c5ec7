// The field page (pgrc-field): renders the state pgrc-field sends as server-sent events, and posts answers.
// Plain JavaScript, no build step. Cards are keyed by experiment id and seed and built once, so a live
// update never clears what a person is typing; only their saved/unsaved part changes.
"use strict";

const field = { timings: [], state: null, later: new Set(JSON.parse(sessionStorage.getItem("pgrc-later") || "[]")) };
window.pgrcField = field; // read by the page's browser test: answer round trips (ms)

const $ = (sel, root = document) => root.querySelector(sel);
const el = (tag, attrs = {}, ...children) => {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") node.className = v; else if (v !== null && v !== undefined) node.setAttribute(k, v);
  }
  for (const c of children) node.append(c);
  return node;
};
const fmt = (v) => (typeof v === "number" ? Number(v.toPrecision(6)).toString() : String(v));
const clock = (s) => {
  if (s === null || s === undefined || !isFinite(s)) return "–";
  s = Math.round(s);
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), r = s % 60;
  return h ? `${h} h ${String(m).padStart(2, "0")} min` : m ? `${m} min ${String(r).padStart(2, "0")} s` : `${r} s`;
};
const keyOf = (e) => `${e.id}:${e.seed}`;

function notice(text, bad = false) {
  const n = $("#notice");
  n.textContent = text;
  n.className = bad ? "notice bad" : "notice";
  n.hidden = !text;
}

function paramList(items, full) { // full: with the center and the bounds; else the change only
  return el("ul", {}, ...items.map((p) => {
    const li = el("li", { class: p.moved ? "moved" : "", "data-param": p.name }, `${p.name} = ${fmt(p.value)}`);
    const bits = [];
    if (p.moved && p.center !== undefined) bits.push(full ? `center ${fmt(p.center)}` : `Δ ${fmt(p.value - p.center)}`);
    if (full && p.bounds) bits.push(`window [${fmt(p.bounds[0])}, ${fmt(p.bounds[1])}]`);
    if (bits.length) li.append(" ", el("span", { class: "c" }, bits.join(" · ")));
    return li;
  }));
}

function input(e, f, label) {
  const id = `f-${e.id}-${f.key}`;
  const choices = f.kind === "bool" ? [["true", "yes (true)"], ["false", "no (false)"]] : f.choices.map((c) => [c, c]);
  const control = f.kind === "number"
    ? el("input", { id, name: f.key, inputmode: "decimal", autocomplete: "off", enterkeyhint: "next" })
    : el("select", { id, name: f.key }, el("option", { value: "" }, "—"), ...choices.map(([v, t]) => el("option", { value: v }, t)));
  const hint = [f.unit && f.kind === "number" ? `in ${f.unit}` : "", f.valid, f.meaning].filter(Boolean).join(" · ");
  return el("label", { for: id }, label || f.key, hint ? el("small", {}, hint) : "", control,
    el("p", { class: "err", "data-for": f.key }));
}

function buildCard(e, s) {
  const form = s.forms[e.form], center = s.centers[e.form] || {};
  const moved = new Set(e.moved);
  const all = form.params.map((name, j) => ({ name, value: e.values[j], moved: moved.has(j), center: center[name],
    bounds: s.bounds[name] }));
  const card = $("#card").content.firstElementChild.cloneNode(true);
  card.id = `exp-${e.id}`;
  card.dataset.key = keyOf(e);
  $(".title", card).textContent = `Experiment ${e.id}`;
  $(".chain", card).textContent = `strategy ${e.strategies.join(", ") || "?"}: ${e.chain.join(" › ")} · seed ${e.seed}`;
  const params = $(".params", card);
  if (moved.size) {
    params.append(el("p", {}, el("strong", {}, `Watch: ${moved.size} parameter(s) differ from the session's center (raw units)`)),
      paramList(all.filter((p) => p.moved), false));
  } else {
    params.append(el("p", {}, "All parameters at the session's center (raw units)."));
  }
  params.append(el("details", {}, el("summary", {}, `All ${all.length} parameters`), paramList(all, true)));
  const terms = $(".terms", card);
  for (const t of form.terms) {
    const fs = el("fieldset", { "data-term": t.name }, el("legend", {}, `${t.name} (weight ${fmt(t.weight)})`));
    fs.append(input(e, t.score, `${t.name}: the term's score`));
    if (t.fields.length) {
      fs.append(el("p", { class: "or" }, "or the measurements it needs:"));
      for (const f of t.fields) fs.append(input(e, f));
    }
    terms.append(fs);
  }
  const roles = $(".roles", card);
  for (const f of form.phases) roles.append(input(e, f));
  $("form", card).addEventListener("submit", (ev) => { ev.preventDefault(); send(card, e, card.replacing ? "replace" : "score"); });
  $(".failed", card).addEventListener("click", () => send(card, e, "failed"));
  $(".undo", card).addEventListener("click", () => send(card, e, "undo"));
  $(".replace", card).addEventListener("click", () => { card.replacing = true; showAnswer(card, card.entry); });
  $(".cancel", card).addEventListener("click", () => { card.replacing = false; showAnswer(card, card.entry); });
  $(".later", card).addEventListener("click", () => {
    field.later.add(card.dataset.key);
    sessionStorage.setItem("pgrc-later", JSON.stringify([...field.later]));
    render(field.state);
  });
  return card;
}

function showAnswer(card, e) {
  card.entry = e;
  $(".place", card).textContent = `· ${e.place} of ${e.of} in this batch`;
  const a = e.answer;
  if (!a) card.replacing = false;
  card.classList.toggle("done", !!a);
  $(".answer", card).hidden = !a;
  $(".params", card).hidden = !!a && !card.replacing;
  $("form", card).hidden = !!a && !card.replacing;
  $(".later", card).hidden = !!card.replacing;
  $(".cancel", card).hidden = !card.replacing;
  $(".save", card).textContent = card.replacing ? "Replace the saved answer" : "Save";
  if (a) {
    const given = Object.entries(a.values).map(([k, v]) => `${k}=${fmt(v)}`).join(" ");
    $(".saved", card).textContent = a.failed !== null && a.failed !== undefined
      ? `Saved: failed${a.failed ? ` (${a.failed})` : ""}${a.by ? `, by ${a.by}` : ""}`
      : `Saved: ${given} · fitness ${a.fitness === null ? "?" : a.fitness.toFixed(4)}${a.by ? `, by ${a.by}` : ""}`;
  }
}

function clearErrors(card) {
  card.querySelectorAll(".err, .form-error").forEach((p) => { p.textContent = ""; });
  card.querySelectorAll("[aria-invalid]").forEach((i) => i.removeAttribute("aria-invalid"));
}

async function send(card, e, action) {
  clearErrors(card);
  const body = { id: e.id, seed: e.seed, action };
  if (action !== "undo") { // with "failed" too: a failed experiment takes no scores, and is refused with them
    body.values = {};
    $("form", card).querySelectorAll(".terms [name], .roles [name]").forEach((i) => { if (i.value.trim()) body.values[i.name] = i.value.trim(); });
  }
  if (action === "failed") {
    body.reason = $("[name=reason]", card).value.trim();
    if (card.replacing) body.replace = true;
  }
  const buttons = card.querySelectorAll("button");
  buttons.forEach((b) => { b.disabled = true; });
  const t0 = performance.now();
  let reply;
  try {
    const r = await fetch("api/answer", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    reply = await r.json();
  } catch (err) {
    reply = { ok: false, error: "not saved: the page cannot reach pgrc-field (is it running?); try again" };
  }
  field.timings.push({ id: e.id, action, ms: performance.now() - t0, ok: reply.ok });
  buttons.forEach((b) => { b.disabled = false; });
  if (!reply.ok) {
    const general = [];
    for (const [key, why] of Object.entries(reply.fields || { "": reply.error })) {
      const spot = key && card.querySelector(`.err[data-for="${CSS.escape(key)}"]`);
      if (spot && !spot.closest("[hidden]")) {
        spot.textContent = why;
        spot.previousElementSibling.setAttribute("aria-invalid", "true");
        if (spot.closest("details")) spot.closest("details").open = true;
      } else general.push(why);
    }
    $(".form-error", card).textContent = general.join("; ");
    notice(`Experiment ${e.id}: not saved — ${reply.error}`, true);
    return;
  }
  notice(reply.message);
  card.replacing = false;
  if (action === "undo" || action === "replace") $("form", card).reset();
  render(reply.state);
}

function render(s) {
  if (!s) return;
  field.state = s;
  $("#run").textContent = s.run;
  const st = $("#status");
  st.textContent = s.says;
  st.className = `status ${s.status}`;
  const p = s.progress;
  $("#progress").textContent = `${p.scored} of at most ${p.max} experiments scored · pace ${p.pace_s === null ? "–" : clock(p.pace_s) + " per experiment"} · about ${clock(p.eta_s)} left (at most)`;
  $("#curve").innerHTML = s.curve; // drawn by pgrc-field from the journal, its text escaped there
  renderRace(s.race);
  const cards = $("#cards");
  const keys = new Set(s.experiments.map(keyOf));
  for (const c of [...cards.children]) if (!keys.has(c.dataset.key)) c.remove();
  for (const k of [...field.later]) if (!keys.has(k)) field.later.delete(k);
  // the experiments still to score first (those put off with "later" at their end), then the scored ones
  const rank = (e) => (e.answer ? 2 : field.later.has(keyOf(e)) ? 1 : 0);
  const order = [...s.experiments].sort((a, b) => rank(a) - rank(b) || a.place - b.place);
  let next = null;
  for (const e of order) {
    let card = document.getElementById(`exp-${e.id}`);
    if (card && card.dataset.key !== keyOf(e)) { card.remove(); card = null; }
    if (!card) card = buildCard(e, s);
    cards.append(card); // in order: later ones at the end
    showAnswer(card, e);
    card.classList.toggle("later", field.later.has(keyOf(e)) && !e.answer);
    card.classList.remove("next");
    if (!e.answer && !next) next = card;
  }
  if (next) next.classList.add("next");
  $("#batch-empty").hidden = s.experiments.length > 0;
  $("#batch-title").textContent = s.experiments.length
    ? `Experiments to score: ${s.experiments.filter((e) => !e.answer).length} of ${s.experiments.length} in this batch left`
    : "Experiments to score";
}

function renderRace(race) {
  $("#race-box").hidden = !race;
  if (!race) return;
  const rows = race.candidates.map((c) => el("tr", {}, el("td", {}, String(c.candidate)), el("td", {}, String(c.evaluations)),
    el("td", {}, c.mean.toFixed(4))));
  $("#race").replaceChildren(el("p", {}, `session ${race.session}`),
    el("table", {}, el("thead", {}, el("tr", {}, el("th", {}, "candidate"), el("th", {}, "evaluations"), el("th", {}, "mean fitness"))),
      el("tbody", {}, ...rows)));
}

function connect() {
  const source = new EventSource("events");
  source.addEventListener("state", (ev) => {
    render(JSON.parse(ev.data));
    if (!field.firstState) { field.firstState = performance.now(); }
  });
  source.addEventListener("error", () => {
    const st = $("#status");
    st.textContent = "the page lost pgrc-field: reconnecting… (answers already saved are kept)";
    st.className = "status offline";
  });
}

connect();
