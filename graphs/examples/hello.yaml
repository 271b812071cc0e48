# The smallest useful graph: count, double in parallel, join, print.
dichflow: 1
name: hello
description: Counts to `n`, doubles each value on two cores, adds the original back, prints the result.
variables:
  n: 10
stages:
  count:
    type: test.counter
    params: {count: "${n}"}
  double:
    type: test.work_parallel
    params: {factor: 2, busy: 100}
  sum:
    type: test.add
  show:
    type: test.print
connections:
  - count.value -> double.value
  - count.value -> sum.a
  - double.value -> sum.b
  - sum.sum -> show.in
