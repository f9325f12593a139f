/* Phone navigation: pydata-sphinx-theme 0.17 attaches the drawer handlers (the
   navigation and the page contents) to the first .primary-toggle and .secondary-toggle
   of the page only (document.querySelector), and at phone width the first ones are
   hidden: the visible buttons did nothing. Every other toggle forwards its click to the
   first, whose handlers open the drawer. (The theme's issue is open upstream.) */
document.addEventListener("DOMContentLoaded", () => {
  for (const cls of [".primary-toggle", ".secondary-toggle"]) {
    const [first, ...others] = document.querySelectorAll(cls);
    if (!first) continue;
    for (const button of others) {
      button.addEventListener("click", (event) => {
        event.preventDefault();
        event.stopPropagation();
        first.click();
      });
    }
  }
});
