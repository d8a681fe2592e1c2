//! Result files: learning curves as CSV, study summaries as JSON, and plots.
