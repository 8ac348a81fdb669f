name: x
run:
  end_time: 5
  policy: fixed
filter:
  kind: dense
