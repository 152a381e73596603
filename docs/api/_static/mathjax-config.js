// MathJax 2.7's configuration (read before MathJax.js loads): the course's own, and
// body[data-math=typeset] once every formula of the page is typeset.
window.MathJax = {
  TeX: {equationNumbers: {autoNumber: "AMS", useLabelIds: true}},
  "HTML-CSS": {availableFonts: [], preferredFont: null, webFont: "STIX-Web",
               imageFont: null, linebreaks: {automatic: true}},
  messageStyle: "none",
  menuSettings: {zoom: "None"},
  AuthorInit: function () {
    MathJax.Hub.Register.StartupHook("End", function () {
      document.body.setAttribute("data-math", "typeset");
    });
  }
};
