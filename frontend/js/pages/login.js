// Sign in with e-mail and password; the API sets an HttpOnly session cookie.
import { api } from "../api.js";
import { field, h, statusLine } from "../dom.js";

export async function render(view, ctx) {
  const email = h("input", { id: "login-email", name: "email", type: "email", autocomplete: "username", required: true });
  const password = h("input", { id: "login-password", name: "password", type: "password", autocomplete: "current-password", required: true });
  const status = statusLine({ id: "login-status" });
  if (ctx.query.get("expired")) status.set("Your session has ended; please sign in again.");
  const form = h("form", { class: "narrow", onSubmit: async (ev) => {
    ev.preventDefault();
    status.set("Signing in…");
    try {
      await api("/auth/login", { method: "POST", json: { email: email.value, password: password.value }, quiet401: true });
      const user = await api("/auth/me");
      await ctx.signedIn(user);
      const next = ctx.query.get("next");
      if (next && next.startsWith("#/") && !next.startsWith("#/login")) location.hash = next;
      else ctx.navigate("/experiments");
    } catch (err) { status.set(err.message, "error"); }
  } },
  field("E-mail", email), field("Password", password),
  h("button", { type: "submit" }, "Sign in"), status);
  view.append(h("h2", {}, "Sign in"), form);
  queueMicrotask(() => email.focus());
}
