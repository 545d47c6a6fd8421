# k Verify Agent samples, strict majority per flag.
name: vote
samples: 3
temperature: 0.7
