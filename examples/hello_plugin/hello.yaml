dichflow: 1
name: hello-plugin
variables:
  greeting: hello
stages:
  greeter: {type: hello.greeter, params: {text: "${greeting}", count: 4}}
  listener: {type: hello.listener, params: {expect: 4}}
connections:
  - greeter.greeting -> listener.greeting
