// The service's page: the jobs as they render (/) and one job (/jobs/ID), kept current by the
// API's server-sent events. EventSource cannot send an Authorization header, so the streams are
// read with fetch() and parsed here; images are fetched with the token too and shown as blob
// URLs. The token is asked for when a request answers 401 and kept in sessionStorage (this tab
// only), never put in a URL.

const TOKEN_KEY = "vkvol-token";
const ENDED = ["completed", "failed", "canceled"];
const RETRYABLE = ["failed", "canceled"];

let token = sessionStorage.getItem(TOKEN_KEY);
let asking = null;

// ---- the API, with the token -------------------------------------------------------------

class HttpError extends Error {
  constructor(status, detail) {
    super(`${status}: ${detail}`);
    this.status = status;
  }
}

async function errorOf(response) {
  let detail = response.statusText;
  try {
    const body = await response.json();
    detail = typeof body.detail === "string" ? body.detail : JSON.stringify(body.detail);
  } catch {
    // not JSON: the status text says enough
  }
  return new HttpError(response.status, detail);
}

// Shows the token form and resolves once a token was given (one form for every waiting call).
function askToken(refused) {
  if (!asking) {
    asking = new Promise((resolve) => {
      const dialog = document.getElementById("login");
      const form = document.getElementById("login-form");
      const input = document.getElementById("token");
      document.getElementById("login-why").textContent = refused
        ? "The service refused that token: give the one its vkvol serve --token-file holds."
        : "This service needs its bearer token (the one vkvol serve --token-file holds). " +
          "It is kept in this tab only.";
      input.value = "";
      form.addEventListener(
        "submit",
        (event) => {
          event.preventDefault();
          token = input.value.trim();
          sessionStorage.setItem(TOKEN_KEY, token);
          dialog.close();
          asking = null;
          resolve();
        },
        { once: true },
      );
      dialog.showModal();
      input.focus();
    });
  }
  return asking;
}

// fetch() with the bearer token, asking for one (again) while the answer is 401.
async function request(path, options = {}) {
  for (;;) {
    const headers = new Headers(options.headers || {});
    if (token) headers.set("Authorization", `Bearer ${token}`);
    const response = await fetch(path, { ...options, headers });
    if (response.status !== 401) return response;
    await askToken(Boolean(token));
  }
}

async function json(path, options) {
  const response = await request(path, options);
  if (!response.ok) throw await errorOf(response);
  return response.json();
}

// ---- server-sent events over fetch() -------------------------------------------------------

// Reads one stream to its end, calling onEvent(name, data) for each event (comments, such as
// the keep-alives, are skipped).
async function readEvents(path, onEvent, signal) {
  const response = await request(path, { signal, headers: { Accept: "text/event-stream" } });
  if (!response.ok) throw await errorOf(response);
  setConnection("live");
  const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
  let buffer = "";
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    buffer += value.replace(/\r\n/g, "\n");
    let end;
    while ((end = buffer.indexOf("\n\n")) >= 0) {
      const block = buffer.slice(0, end);
      buffer = buffer.slice(end + 2);
      let name = "message";
      const data = [];
      for (const line of block.split("\n")) {
        if (line === "" || line.startsWith(":")) continue;
        const colon = line.indexOf(":");
        const field = colon < 0 ? line : line.slice(0, colon);
        let text = colon < 0 ? "" : line.slice(colon + 1);
        if (text.startsWith(" ")) text = text.slice(1);
        if (field === "event") name = text;
        else if (field === "data") data.push(text);
      }
      if (data.length) onEvent(name, JSON.parse(data.join("\n")));
    }
  }
}

function sleep(ms, signal) {
  return new Promise((resolve) => {
    const timer = setTimeout(resolve, ms);
    signal.addEventListener("abort", () => {
      clearTimeout(timer);
      resolve();
    });
  });
}

// Follows a stream, connecting again (with a growing pause) when it drops, until `finished()`
// says the stream ended for good or the view is left. A 404 is handed to onMissing.
async function follow(path, onEvent, signal, { finished = () => false, onMissing } = {}) {
  let pause = 500;
  while (!signal.aborted) {
    try {
      await readEvents(path, (name, data) => {
        pause = 500;
        onEvent(name, data);
      }, signal);
      if (finished()) return;
    } catch (error) {
      if (signal.aborted) return;
      if (error.status === 404 && onMissing) return onMissing(error);
      setConnection("down", `the stream dropped (${error.message}); connecting again`);
    }
    await sleep(pause, signal);
    pause = Math.min(pause * 2, 10000);
  }
}

function setConnection(state, why = "") {
  const badge = document.getElementById("connection");
  badge.className = `connection ${state}`;
  badge.textContent = state === "live" ? "live" : "reconnecting";
  badge.title = why || "the live stream from the service";
}

// ---- artifacts as blob URLs ----------------------------------------------------------------

const blobs = new Map(); // artifact file name -> Promise of a blob URL (null when missing)

function artifactUrl(file) {
  if (!blobs.has(file)) {
    const made = request(`/v1/artifacts/${encodeURIComponent(file)}`)
      .then((response) => (response.ok ? response.blob() : null))
      .then((blob) => (blob ? URL.createObjectURL(blob) : null))
      .catch(() => {
        blobs.delete(file); // a dropped connection: try again next time
        return null;
      });
    blobs.set(file, made);
  }
  return blobs.get(file);
}

// Thumbnails load when they scroll into view: a sweep of a thousand points fetches what is seen.
const onScreen = new IntersectionObserver((entries) => {
  for (const entry of entries) {
    if (!entry.isIntersecting) continue;
    onScreen.unobserve(entry.target);
    loadImage(entry.target);
  }
});

async function loadImage(img) {
  const file = img.dataset.artifact;
  const url = await artifactUrl(file);
  if (img.dataset.artifact !== file) return; // another image was asked for meanwhile
  if (url) img.src = url;
  else img.alt = "(artifact not available)";
}

function showArtifact(img, file) {
  if (img.dataset.artifact === file) return;
  img.dataset.artifact = file;
  img.removeAttribute("src");
  onScreen.observe(img);
}

async function download(file, saveAs) {
  const url = await artifactUrl(file);
  if (!url) return toast(`${file} is not available`);
  const link = element("a", { href: url, download: saveAs });
  document.body.append(link);
  link.click();
  link.remove();
}

// Shows an artifact image large, over the page.
async function enlarge(file, title) {
  const url = await artifactUrl(file);
  if (!url) return toast(`${file} is not available`);
  const dialog = element("dialog", { className: "enlarged" });
  const img = element("img", { src: url, alt: title });
  const close = element("button", { type: "button", textContent: "Close" });
  close.addEventListener("click", () => dialog.close());
  dialog.addEventListener("close", () => dialog.remove());
  dialog.append(element("p", { textContent: title }), img, element("p", {}, [close]));
  document.body.append(dialog);
  dialog.showModal();
}

// ---- small helpers -----------------------------------------------------------------------

function element(tag, properties = {}, children = []) {
  const made = Object.assign(document.createElement(tag), properties);
  made.append(...children);
  return made;
}

function stateBadge(badge, state) {
  badge.textContent = state;
  badge.className = `state state-${state}`;
}

function when(seconds) {
  return new Date(seconds * 1000).toLocaleString();
}

function sceneName(spec) {
  const path = (spec && spec.scene_path) || "scene";
  return path.split("/").pop().replace(/\.toml$/, "");
}

function toast(message) {
  const note = element("div", { className: "toast", role: "alert", textContent: message });
  document.body.append(note);
  setTimeout(() => note.remove(), 6000);
}

function thumbnail(file, title) {
  if (!file) return element("div", { className: "thumb-empty" });
  const img = element("img", { className: "thumb", alt: title, title });
  showArtifact(img, file);
  return img;
}

// ---- the list of jobs ----------------------------------------------------------------------

function showList(view, signal) {
  view.replaceChildren(document.getElementById("list-template").content.cloneNode(true));
  document.title = "vkvol render jobs";
  const body = view.querySelector("#jobs tbody");
  const rows = new Map(); // job id -> its row

  function row(job) {
    let tr = rows.get(job.id);
    if (!tr) {
      tr = element("tr");
      tr.dataset.jobId = job.id;
      tr.addEventListener("click", (event) => {
        if (!event.target.closest("a")) navigate(`/jobs/${encodeURIComponent(job.id)}`);
      });
      const link = element("a", { href: `/jobs/${encodeURIComponent(job.id)}` });
      link.dataset.route = "";
      tr.append(
        element("td", { className: "thumbnail" }),
        element("td", { className: "name" }, [link]),
        element("td", {}, [element("span", { className: "state" })]),
        element("td", {}, [element("progress", { max: 1, value: 0 })]),
        element("td", { className: "count" }),
        element("td", { className: "created" }),
        element("td", { className: "id", textContent: job.id.slice(0, 8), title: job.id }),
      );
      rows.set(job.id, tr);
    }
    const name = `${job.name}`;
    tr.querySelector(".name a").textContent = name;
    stateBadge(tr.querySelector(".state"), job.state);
    tr.querySelector("progress").value = job.progress;
    const ended = Math.round(job.progress * job.tasks);
    tr.querySelector(".count").textContent = `${ended}/${job.tasks}`;
    tr.querySelector(".created").textContent = when(job.created_at);
    const cell = tr.querySelector(".thumbnail");
    if ((cell.dataset.artifact || "") !== (job.thumbnail || "")) {
      cell.dataset.artifact = job.thumbnail || "";
      cell.replaceChildren(thumbnail(job.thumbnail, `${name}: its first image`));
    }
    return tr;
  }

  follow("/v1/events", (name, jobs) => {
    if (name !== "jobs") return;
    const shown = jobs.map(row);
    const kept = new Set(jobs.map((job) => job.id));
    for (const id of [...rows.keys()]) if (!kept.has(id)) rows.delete(id);
    body.replaceChildren(...shown);
    view.querySelector("#empty").hidden = jobs.length > 0;
  }, signal);
}

// ---- one job -------------------------------------------------------------------------------

function showJob(view, jobId, signal) {
  view.replaceChildren(document.getElementById("job-template").content.cloneNode(true));
  const $ = (selector) => view.querySelector(selector);
  const rows = new Map(); // task index -> its row
  let last = null; // the job as last shown
  let reportShown = null;

  function render(job) {
    last = job;
    const name = sceneName(job.spec);
    document.title = `${name} — vkvol`;
    $("#job-name").textContent = name;
    stateBadge($("#job-state"), job.state);
    $("#job-progress").value = job.progress;
    const ended = job.tasks.filter((task) => ENDED.includes(task.state)).length;
    $("#job-counts").textContent = `${ended} of ${job.tasks.length} tasks ended`;
    $("#job-id").textContent = job.id;
    $("#job-created").textContent = when(job.created_at);
    $("#job-scene").textContent = job.spec.scene_path || "";
    $("#job-priority").textContent = String(job.priority);
    $("#cancel").disabled = ENDED.includes(job.state) || job.state === "cancel-requested";
    $("#retry").disabled = !RETRYABLE.includes(job.state);
    $("#job-error").hidden = !job.error;
    $("#job-error").textContent = job.error || "";

    const artifacts = job.artifacts || {};
    $("#flipbook-section").hidden = !artifacts.flipbook;
    if (artifacts.flipbook) showArtifact($("#flipbook"), artifacts.flipbook);
    $("#report-section").hidden = !artifacts.report;
    if (artifacts.report && reportShown !== artifacts.report) {
      reportShown = artifacts.report;
      showReport($("#report"), artifacts.report);
    }
    $("#tasks tbody").replaceChildren(...job.tasks.map(taskRow));
  }

  function taskRow(task) {
    let tr = rows.get(task.index);
    if (!tr) {
      tr = element("tr");
      tr.dataset.taskIndex = String(task.index);
      tr.append(
        element("td", { className: "thumbnail" }),
        element("td", { className: "name" }),
        element("td", { className: "overrides" }),
        element("td", {}, [element("span", { className: "state" })]),
        element("td", { className: "attempt" }),
        element("td", { className: "gpu-ms" }),
        element("td", {}, [element("pre", { className: "error" })]),
        element("td", { className: "files" }),
      );
      rows.set(task.index, tr);
    }
    const images = (task.result && task.result.images) || [];
    const image = images[0];
    tr.querySelector(".name").textContent =
      task.result && task.result.cached ? `${task.name} (cached)` : task.name;
    tr.querySelector(".overrides").textContent = task.overrides.join("  ");
    stateBadge(tr.querySelector(".state"), task.state);
    tr.querySelector(".attempt").textContent = String(task.attempt);
    tr.querySelector(".gpu-ms").textContent = image ? image.gpu_ms.toFixed(3) : "";
    tr.querySelector(".error").textContent = task.error || "";
    const png = image ? `${image.png}.png` : "";
    const cell = tr.querySelector(".thumbnail");
    if ((cell.dataset.artifact || "") !== png) {
      cell.dataset.artifact = png;
      const thumb = thumbnail(png, `${task.name}: click for the full image`);
      if (png) thumb.addEventListener("click", () => enlarge(png, task.name));
      cell.replaceChildren(thumb);
      const files = tr.querySelector(".files");
      files.replaceChildren();
      for (const kind of image ? ["exr", "png"] : []) {
        const file = `${image[kind]}.${kind}`;
        const link = element("a", {
          href: `/v1/artifacts/${file}`,
          textContent: kind.toUpperCase(),
          title: `download ${image.name}.${kind}`,
        });
        link.addEventListener("click", (event) => {
          event.preventDefault();
          download(file, `${image.name}.${kind}`);
        });
        files.append(link);
      }
    }
    return tr;
  }

  let streaming = false;
  function watch() {
    if (streaming) return;
    streaming = true;
    follow(`/v1/jobs/${encodeURIComponent(jobId)}/events`, (name, job) => {
      if (name === "job") render(job);
    }, signal, {
      finished: () => last !== null && ENDED.includes(last.state),
      onMissing: () => {
        view.replaceChildren(
          element("p", {}, [element("a", { href: "/", textContent: "← all jobs" })]),
          element("h1", { textContent: `No job ${jobId}` }),
        );
        view.querySelector("a").dataset.route = "";
      },
    }).finally(() => {
      streaming = false;
    });
  }

  $("#cancel").addEventListener("click", async () => {
    if (!last || !confirm(`Cancel the job ${sceneName(last.spec)} (${last.id.slice(0, 8)})?`)) {
      return;
    }
    try {
      render(await json(`/v1/jobs/${encodeURIComponent(jobId)}/cancel`, { method: "POST" }));
    } catch (error) {
      toast(`cancel: ${error.message}`);
    }
  });
  $("#retry").addEventListener("click", async () => {
    try {
      render(await json(`/v1/jobs/${encodeURIComponent(jobId)}/retry`, { method: "POST" }));
      watch(); // its stream ended with the job: follow it again
    } catch (error) {
      toast(`retry: ${error.message}`);
    }
  });
  $("#flipbook-link").addEventListener("click", (event) => {
    event.preventDefault();
    const file = last && last.artifacts && last.artifacts.flipbook;
    if (file) enlarge(file, "flipbook");
  });
  watch();
}

// The report (a JSON artifact): its lists of records as tables, its other values as a list.
async function showReport(place, file) {
  let report;
  try {
    report = await json(`/v1/artifacts/${encodeURIComponent(file)}`);
  } catch (error) {
    place.textContent = `the report is not available (${error.message})`;
    return;
  }
  const parts = [];
  const facts = element("dl", { className: "facts" });
  const entries = Array.isArray(report) ? [["points", report]] : Object.entries(report);
  for (const [key, value] of entries) {
    if (Array.isArray(value) && value.length && value.every(isRecord)) {
      parts.push(element("h3", { textContent: key }), recordTable(value));
    } else {
      facts.append(element("dt", { textContent: key }), element("dd", { textContent: cell(value) }));
    }
  }
  place.replaceChildren(...(facts.childElementCount ? [facts] : []), ...parts);
}

function isRecord(value) {
  return value !== null && typeof value === "object" && !Array.isArray(value);
}

const DIGEST = /^[0-9a-f]{64}$/;

// A value as a table cell's text: a content digest shortened, a list of plain values joined.
function cell(value) {
  if (typeof value === "number") return Number.isInteger(value) ? String(value) : value.toPrecision(4);
  if (value === null || value === undefined) return "";
  if (typeof value === "string") return DIGEST.test(value) ? `${value.slice(0, 12)}…` : value;
  if (Array.isArray(value) && !value.some((item) => typeof item === "object")) {
    return value.map(cell).join("  ");
  }
  if (typeof value === "object") return JSON.stringify(value);
  return String(value);
}

// A record's fields, nested records (and lists of one record, such as a point's one image)
// spread into columns named `outer.inner`.
function flatten(record, prefix = "", into = {}) {
  for (const [key, value] of Object.entries(record)) {
    const name = prefix + key;
    if (isRecord(value)) flatten(value, `${name}.`, into);
    else if (Array.isArray(value) && value.length === 1 && isRecord(value[0])) {
      flatten(value[0], `${name}.`, into);
    } else into[name] = value;
  }
  return into;
}

function recordTable(records) {
  const rows = records.map((record) => flatten(record));
  const columns = [...new Set(rows.flatMap((row) => Object.keys(row)))];
  const head = element("tr", {}, columns.map((key) => element("th", { textContent: key })));
  const body = rows.map((row) =>
    element(
      "tr",
      {},
      columns.map((key) => {
        const full = typeof row[key] === "string" ? row[key] : "";
        return element("td", { textContent: cell(row[key]), title: full });
      }),
    ),
  );
  return element("table", { className: "report" }, [
    element("thead", {}, [head]),
    element("tbody", {}, body),
  ]);
}

// ---- routes --------------------------------------------------------------------------------

let leaving = null; // aborts the shown view's streams when another is shown

function route() {
  if (leaving) leaving.abort();
  leaving = new AbortController();
  const view = document.getElementById("view");
  const match = location.pathname.match(/^\/jobs\/([^/]+)\/?$/);
  if (match) showJob(view, decodeURIComponent(match[1]), leaving.signal);
  else showList(view, leaving.signal);
}

function navigate(path) {
  history.pushState(null, "", path);
  route();
}

document.addEventListener("click", (event) => {
  const link = event.target.closest("a[data-route]");
  if (!link || event.button !== 0 || event.ctrlKey || event.metaKey || event.shiftKey) return;
  event.preventDefault();
  navigate(link.getAttribute("href"));
});
window.addEventListener("popstate", route);
// The token form stays until a token is given: Escape would leave every call waiting.
document.getElementById("login").addEventListener("cancel", (event) => event.preventDefault());
route();
